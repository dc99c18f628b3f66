// The socket `history` request: argument parsing and the rows returned.
#include "temp_db.hpp"

namespace hydro::history::test {
namespace {

using nlohmann::json;

TEST(HistoryQueryTest, ParsesArgumentsAndNamesBadOnes) {
  struct Case {
    const char* request;
    const char* error;  // substring of what(), "" = valid
  };
  const Case cases[] = {
      {R"({"id":1,"cmd":"history"})", ""},
      {R"({"cmd":"history","since_s":1714557600,"until_s":1714564800.5,"kinds":["doses"],"limit":5,"bucket_s":60})", ""},
      {R"({"cmd":"history","since_s":"yesterday"})", "since_s must be a number"},
      {R"({"cmd":"history","since_s":-1})", "since_s is out of range"},
      {R"({"cmd":"history","since_s":1714564800,"until_s":1714557600})", "since_s must not be after until_s"},
      {R"({"cmd":"history","kinds":[]})", "kinds must be a non-empty array"},
      {R"({"cmd":"history","kinds":["dozes"]})", "unknown kind \"dozes\""},
      {R"({"cmd":"history","limit":0})", "limit must be an integer in 1..100000"},
      {R"({"cmd":"history","limit":1.5})", "limit must be an integer"},
      {R"({"cmd":"history","bucket_s":0.5})", "bucket_s must be 0 or at least 1"},
      {R"({"cmd":"history","bucket_s":-3})", "bucket_s must be a number"},
      {R"({"cmd":"history","sinse_s":3})", "unknown argument 'sinse_s'"},
      {R"([1,2])", "must be a JSON object"},
  };
  for (const auto& c : cases) {
    SCOPED_TRACE(c.request);
    const json req = json::parse(c.request);
    if (*c.error == '\0') {
      EXPECT_NO_THROW(parse_history_query(req, kT0));
    } else {
      try {
        parse_history_query(req, kT0);
        ADD_FAILURE() << "accepted";
      } catch (const std::invalid_argument& e) {
        EXPECT_NE(std::string(e.what()).find(c.error), std::string::npos) << e.what();
      }
    }
  }
  const auto d = parse_history_query(json::parse(R"({"cmd":"history"})"), kT0);
  EXPECT_EQ(d.until_ms, kT0);
  EXPECT_EQ(d.since_ms, kT0 - HistoryQuery::kDefaultSpanMs);
  EXPECT_EQ(d.kinds.size(), std::size(kKinds));
  EXPECT_EQ(d.limit, HistoryQuery::kDefaultLimit);
  const auto f = parse_history_query(
      json::parse(R"({"since_s":1714557600,"until_s":1714564800.5,"kinds":["doses"],"bucket_s":60})"),
      kT0);
  EXPECT_EQ(f.since_ms, kT0);
  EXPECT_EQ(f.until_ms, kT0 + 7'200'500);
  EXPECT_EQ(f.kinds, std::set<std::string>{"doses"});
  EXPECT_EQ(f.bucket_ms, 60'000);
}

TEST(HistoryQueryTest, RangeLimitAndTruncationKeepTheNewestRows) {
  TempDir dir;
  History h({}, dir.path());
  for (int i = 0; i < 10; ++i) h.add_reading(reading(kT0 + i * 1000, 5.0 + i * 0.1, 300, 20));
  HistoryQuery q;
  q.since_ms = kT0 + 2000;
  q.until_ms = kT0 + 8000;
  q.kinds = {"readings"};
  json r = h.query(q);
  ASSERT_EQ(r["readings"].size(), 7u);
  EXPECT_EQ(r["readings"].front()["time"], "2024-05-01T10:00:02.000Z");
  EXPECT_EQ(r["truncated"], json::array());
  q.limit = 3;
  r = h.query(q);
  ASSERT_EQ(r["readings"].size(), 3u);
  EXPECT_EQ(r["readings"][0]["time"], "2024-05-01T10:00:06.000Z") << "oldest first";
  EXPECT_EQ(r["readings"][2]["time"], "2024-05-01T10:00:08.000Z");
  EXPECT_EQ(r["truncated"], json::array({"readings"}));
  EXPECT_EQ(r["since"], "2024-05-01T10:00:02.000Z");
}

TEST(HistoryQueryTest, BucketsAverageReadingsAndUnionFaults) {
  TempDir dir;
  History h({}, dir.path());
  for (int i = 0; i < 6; ++i) {
    Reading rd = reading(kT0 + i * 10'000, 5.0 + i, 300 + 10 * i, 20);
    if (i == 4) rd.faults = {"tds_probe_spike"};
    if (i >= 3) rd.ph.reset();
    h.add_reading(rd);
  }
  HistoryQuery q;
  q.since_ms = kT0;
  q.until_ms = kT0 + 60'000;
  q.kinds = {"readings"};
  q.bucket_ms = 30'000;
  const json rows = h.query(q)["readings"];
  ASSERT_EQ(rows.size(), 2u);
  EXPECT_DOUBLE_EQ(rows[0]["ph"].get<double>(), 6.0);
  EXPECT_DOUBLE_EQ(rows[0]["tds_ppm"].get<double>(), 310.0);
  EXPECT_EQ(rows[0]["n"], 3);
  EXPECT_TRUE(rows[1]["ph"].is_null()) << "faulty for the whole bucket";
  EXPECT_EQ(rows[1]["faults"], json::array({"tds_probe_spike"}));
  EXPECT_EQ(rows[1]["time"], "2024-05-01T10:00:30.000Z");
}

TEST(HistoryQueryTest, DosesAndEventsComeBackAsDocumented) {
  TempDir dir;
  History h({}, dir.path());
  DoseRecord d = dose(41, "ph_up", 1250, kT0);
  h.dose_pending(d);
  h.dose_sent(41, kT0 + 5);
  h.dose_done(41, kT0 + 1255);
  h.append_event(kT0, {{"type", "dose_started"}, {"dose_id", 41}});
  HistoryQuery q;
  q.since_ms = kT0 - 1000;
  q.until_ms = kT0 + 2000;
  q.kinds = {"doses", "events"};
  const json r = h.query(q);
  const json& row = r["doses"].at(0);
  EXPECT_EQ(row["id"], 41);
  EXPECT_EQ(row["pump"], "ph_up");
  EXPECT_EQ(row["pulse_ms"], 1250);
  EXPECT_DOUBLE_EQ(row["volume_ml"].get<double>(), 2.5);
  EXPECT_EQ(row["state"], "done");
  EXPECT_EQ(row["sent_at"], "2024-05-01T10:00:00.005Z");
  EXPECT_EQ(row["finished_at"], "2024-05-01T10:00:01.255Z");
  EXPECT_TRUE(row["error"].is_null());
  EXPECT_EQ(r["events"].at(0)["type"], "dose_started");
  EXPECT_EQ(r["events"].at(0)["seq"], 1);
}

}  // namespace
}  // namespace hydro::history::test
