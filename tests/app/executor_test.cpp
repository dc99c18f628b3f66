// The Executor between a real Controller (virtual clock) and fakes of the link
// and the history: what is written, in which order, and what the core hears.
#include <gtest/gtest.h>

#include <deque>
#include <functional>
#include <optional>
#include <stdexcept>
#include <string>
#include <vector>

#include "hydro/app/executor.hpp"

namespace hydro::app {
namespace {

using nlohmann::json;

// Every call in one log, so tests can check order across link and history.
struct Log {
  std::vector<std::string> lines;
  void add(std::string s) { lines.push_back(std::move(s)); }
  [[nodiscard]] std::ptrdiff_t at(const std::string& s) const {
    const auto it = std::find(lines.begin(), lines.end(), s);
    return it == lines.end() ? -1 : it - lines.begin();
  }
};

class FakeLink final : public link::PulsePort {
 public:
  explicit FakeLink(Log& log) : log_(log) {}
  void pulse(link::Channel channel, int pulse_ms, Handler<link::PulseReply> done) override {
    log_.add("PULSE " + std::string(protocol::name(channel)) + " " + std::to_string(pulse_ms));
    pulses.push_back({channel, pulse_ms, std::move(done)});
  }
  void stop_all(Handler<link::Done> done) override {
    log_.add("STOP");
    done(link::Done{});
  }
  // Answers the oldest pulse, as the firmware would.
  void answer(link::Result<link::PulseReply> r) {
    auto p = std::move(pulses.front());
    pulses.pop_front();
    p.done(std::move(r));
  }
  struct Pulse {
    link::Channel channel;
    int pulse_ms;
    Handler<link::PulseReply> done;
  };
  std::deque<Pulse> pulses;

 private:
  Log& log_;
};

class FakeJournal final : public history::Journal {
 public:
  explicit FakeJournal(Log& log) : log_(log) {}
  // As History does (the record written before it returns), unless
  // hold_pending: then as Writer does, later, when the test calls write_held().
  void dose_pending(const history::DoseRecord& d, Recorded done) override {
    auto write = [this, d, done = std::move(done)] {
      if (fail_pending) {
        done("disk full");
        return;
      }
      log_.add("pending " + std::to_string(d.id) + " " + d.pump);
      done("");
    };
    if (hold_pending)
      held.push_back(std::move(write));
    else
      write();
  }
  void write_held() {
    auto h = std::move(held);
    held.clear();
    for (auto& w : h) w();
  }
  void dose_sent(std::int64_t id, std::int64_t) override { log_.add("sent " + std::to_string(id)); }
  void dose_done(std::int64_t id, std::int64_t) override { log_.add("done " + std::to_string(id)); }
  void dose_rejected(std::int64_t id, std::int64_t, const std::string& e) override {
    log_.add("rejected " + std::to_string(id) + " " + e);
  }
  void dose_interrupted(std::int64_t id, std::int64_t, const std::string& e) override {
    log_.add("interrupted " + std::to_string(id) + " " + e);
  }
  void alarm_raised(std::int64_t id, std::string_view code, std::string_view,
                    std::int64_t) override {
    log_.add("alarm " + std::to_string(id) + " " + std::string(code));
  }
  void alarm_cleared(std::int64_t id, std::int64_t, std::string_view) override {
    log_.add("cleared " + std::to_string(id));
  }
  void cycle_event(std::int64_t, std::string_view from, std::string_view to,
                   std::string_view) override {
    log_.add("cycle " + std::string(from) + "->" + std::string(to));
  }
  std::int64_t fill_started(std::int64_t, std::optional<double>, std::string_view) override {
    log_.add("fill started");
    return 7;
  }
  void fill_finished(std::int64_t id, std::int64_t, std::optional<double>,
                     std::string_view outcome) override {
    log_.add("fill finished " + std::to_string(id) + " " + std::string(outcome));
  }
  json append_event(std::int64_t, json event) override {
    event["seq"] = static_cast<std::int64_t>(events.size()) + 1;
    events.push_back(event);
    return event;
  }
  std::vector<json> events_after(std::int64_t after, std::size_t limit) override {
    std::vector<json> out;
    for (const auto& e : events)
      if (e["seq"].get<std::int64_t>() > after && out.size() < limit) out.push_back(e);
    return out;
  }
  void save_state(std::string_view key, const json& value) override {
    log_.add("state " + std::string(key));
    state[std::string(key)] = value;
  }
  [[nodiscard]] std::vector<std::string> event_types() const {
    std::vector<std::string> t;
    for (const auto& e : events) t.push_back(e["type"].get<std::string>());
    return t;
  }

  // The dose_finished event of a dose (null if none).
  [[nodiscard]] json finished(std::int64_t dose_id) const {
    for (const auto& e : events)
      if (e["type"] == "dose_finished" && e["dose_id"] == dose_id) return e;
    return nullptr;
  }

  bool fail_pending = false;
  bool hold_pending = false;
  std::vector<std::function<void()>> held;
  std::vector<json> events;
  json state = json::object();

 private:
  Log& log_;
};

class ExecutorTest : public ::testing::Test {
 protected:
  ExecutorTest()
      : controller_(core::ControllerConfig{}, [](double, double) { return core::FisOutput{}; }),
        executor_(controller_, link_, journal_, [this] { return now_; }) {
    executor_.apply(controller_.on_start(now_, {}));
    executor_.apply(controller_.on_link(now_, true));
  }

  // A manual dose of pH Up, as the dispatcher carries it out.
  void dose(int ms) {
    auto r = controller_.manual_dose(now_, core::Pump::ph_up, ms);
    ASSERT_TRUE(r.ok) << r.error;
    executor_.apply(r.actions);
  }
  static link::Error lost() {
    link::Error e;
    e.kind = link::Error::Kind::link_lost;
    e.message = "reply lost";
    e.maybe_executed = true;
    return e;
  }

  core::Now now_{1000, 1714543200000, 0};
  Log log_;
  FakeLink link_{log_};
  FakeJournal journal_{log_};
  core::Controller controller_;
  Executor executor_;
};

TEST_F(ExecutorTest, ADoseIsDurableBeforeItsPulseAndClosedByItsDone) {
  dose(500);
  ASSERT_EQ(link_.pulses.size(), 1u);
  // The core's totals, then the pending row, then the PULSE.
  const auto state = log_.at("state core");
  const auto pending = log_.at("pending 1 ph_up");
  const auto pulse = log_.at("PULSE ph_up 500");
  ASSERT_GE(state, 0);
  EXPECT_LT(state, pending);
  EXPECT_LT(pending, pulse);

  link_.answer(link::PulseReply{link::Channel::ph_up, 500});
  EXPECT_GE(log_.at("sent 1"), 0);
  ASSERT_TRUE(executor_.running(core::Pump::ph_up));
  executor_.pulse_done(core::Pump::ph_up, 480, core::Controller::DoneEnd::timer);
  EXPECT_GE(log_.at("done 1"), 0);
  EXPECT_FALSE(executor_.running(core::Pump::ph_up));
  const auto& last = journal_.events.back();
  EXPECT_EQ(last["type"], "dose_finished");
  EXPECT_EQ(last["outcome"], "done");
  EXPECT_EQ(last["pulse_ms"], 480);  // the firmware's count
}

TEST_F(ExecutorTest, NoRecordNoPulseAndTheCoreIsTold) {
  journal_.fail_pending = true;
  dose(500);
  EXPECT_TRUE(link_.pulses.empty());
  // The core heard the rejection: the next dose is not refused as busy.
  journal_.fail_pending = false;
  dose(300);
  ASSERT_EQ(link_.pulses.size(), 1u);
  EXPECT_EQ(link_.pulses.front().pulse_ms, 300);
}

// The alarm the core raised last (empty if none).
std::string last_alarm_message(const core::Controller& c, const core::Now& n) {
  const auto st = c.status(n);
  return st.alarms.empty() ? "" : st.alarms.back().message;
}

TEST_F(ExecutorTest, ADoseThatCannotBeRecordedIsHydrodsRefusalNotTheFirmwares) {
  journal_.fail_pending = true;
  std::optional<Executor::Fate> fate;
  auto r = controller_.manual_dose(now_, core::Pump::ph_up, 500);
  ASSERT_TRUE(r.ok);
  executor_.on_settled(1, [&](const Executor::Fate& f) { fate = f; });
  executor_.apply(r.actions);
  ASSERT_TRUE(fate);
  EXPECT_EQ(fate->kind, Executor::Fate::Kind::refused);
  EXPECT_NE(fate->detail.find("disk full"), std::string::npos) << fate->detail;
  const auto msg = last_alarm_message(controller_, now_);
  EXPECT_EQ(msg.rfind("hydrod did not send PULSE ph_up 500 ms", 0), 0u) << msg;
}

// The record is written off the loop: a STOP (pause) that comes while it is
// being written must not be followed by that dose's PULSE.
TEST_F(ExecutorTest, AStopWhileTheRecordIsWrittenCancelsThePulse) {
  journal_.hold_pending = true;
  std::optional<Executor::Fate> fate;
  auto r = controller_.manual_dose(now_, core::Pump::ph_up, 500);
  ASSERT_TRUE(r.ok);
  executor_.on_settled(1, [&](const Executor::Fate& f) { fate = f; });
  executor_.apply(r.actions);
  EXPECT_TRUE(link_.pulses.empty());
  EXPECT_FALSE(fate);
  executor_.apply({core::SendStop{"paused by operator"}});
  journal_.write_held();
  EXPECT_TRUE(link_.pulses.empty()) << "a PULSE went out after the STOP";
  ASSERT_TRUE(fate);
  EXPECT_EQ(fate->kind, Executor::Fate::Kind::refused);
  EXPECT_GE(log_.at("rejected 1 stopped: paused by operator"), 0);
  EXPECT_EQ(journal_.finished(1)["outcome"], "rejected");
  // A cancellation is no fault: no alarm, and today's total is refunded.
  EXPECT_TRUE(controller_.status(now_).alarms.empty());
  EXPECT_EQ(controller_.status(now_).pumps[core::index(core::Pump::ph_up)].today.ms, 0);
}

TEST_F(ExecutorTest, TheDosesFateIsKnownOnlyOnceTheFirmwareAnswers) {
  std::optional<Executor::Fate> fate;
  auto r = controller_.manual_dose(now_, core::Pump::ph_up, 500);
  ASSERT_TRUE(r.ok);
  executor_.on_settled(1, [&](const Executor::Fate& f) { fate = f; });
  executor_.apply(r.actions);
  EXPECT_FALSE(fate) << "settled before the firmware answered";
  link::Error e;
  e.kind = link::Error::Kind::refused;
  e.code = "failsafe";
  e.message = "ERR PULSE failsafe";
  bool failsafe_seen = false;
  executor_.on_failsafe_refusal([&] { failsafe_seen = true; });
  link_.answer(e);
  ASSERT_TRUE(fate);
  EXPECT_EQ(fate->kind, Executor::Fate::Kind::refused);
  EXPECT_TRUE(failsafe_seen);
  EXPECT_EQ(last_alarm_message(controller_, now_).rfind("firmware refused PULSE", 0), 0u);

  fate.reset();
  auto again = controller_.manual_dose(now_, core::Pump::ph_up, 300);
  ASSERT_TRUE(again.ok) << again.error;
  executor_.on_settled(2, [&](const Executor::Fate& f) { fate = f; });
  executor_.apply(again.actions);
  link_.answer(link::PulseReply{link::Channel::ph_up, 300});
  ASSERT_TRUE(fate);
  EXPECT_EQ(fate->kind, Executor::Fate::Kind::running);
}

TEST_F(ExecutorTest, ALostReplyStaysCountedAsInterrupted) {
  dose(500);
  link_.answer(lost());
  EXPECT_GE(log_.at("interrupted 1 reply lost"), 0);
  EXPECT_EQ(log_.at("rejected 1 reply lost"), -1);
  EXPECT_EQ(journal_.finished(1)["outcome"], "interrupted");
}

TEST_F(ExecutorTest, ARefusedPulseIsRejectedAndTheCoreMayDoseAgain) {
  dose(500);
  link::Error e;
  e.kind = link::Error::Kind::refused;
  e.code = "cap";
  e.message = "ERR cap";
  link_.answer(e);
  EXPECT_GE(log_.at("rejected 1 ERR cap"), 0);
  EXPECT_EQ(journal_.finished(1)["outcome"], "rejected");
  // The core raises its alarm from the rejection it was told of.
  EXPECT_EQ(journal_.event_types().back(), "alarm_raised");
  dose(200);
  EXPECT_EQ(link_.pulses.size(), 1u);
}

TEST_F(ExecutorTest, StopAndLinkLossInterruptTheDoseInFlight) {
  dose(500);
  link_.answer(link::PulseReply{link::Channel::ph_up, 500});
  executor_.apply({core::SendStop{"operator"}});
  EXPECT_GE(log_.at("STOP"), 0);
  EXPECT_GE(log_.at("interrupted 1 stopped: operator"), 0);
  EXPECT_FALSE(executor_.running(core::Pump::ph_up));
  // Nothing left in flight: a second interruption writes nothing.
  const auto n = log_.lines.size();
  executor_.interrupt_running("link lost");
  EXPECT_EQ(log_.lines.size(), n);
}

TEST_F(ExecutorTest, AFillIsRecordedUnderTheIdItWasGiven) {
  executor_.apply({core::FillStarted{12.5, "low"}});
  executor_.apply({core::FillFinished{core::FillOutcome::timeout, 14.0, "no rise"}});
  EXPECT_GE(log_.at("fill started"), 0);
  EXPECT_GE(log_.at("fill finished 7 timeout"), 0);
  // A finish without a start (after a restart) writes no fill row.
  executor_.apply({core::FillFinished{core::FillOutcome::stopped, 14.0, ""}});
  EXPECT_EQ(std::count(log_.lines.begin(), log_.lines.end(), "fill finished 7 timeout"), 1);
  EXPECT_EQ(journal_.event_types().back(), "fill_finished");
}

TEST_F(ExecutorTest, AlarmsAndCycleChangesWakeTheStatusLine) {
  int woken = 0;
  executor_.on_status_change([&] { ++woken; });
  executor_.apply({core::AlarmRaised{3, "ph_stuck", "pH stuck"}});
  executor_.apply({core::AlarmCleared{3, "ph_stuck"}});
  executor_.apply({core::FillStarted{12.5, "low"}});
  EXPECT_EQ(woken, 2);
  EXPECT_GE(log_.at("alarm 3 ph_stuck"), 0);
  EXPECT_GE(log_.at("cleared 3"), 0);
}

TEST_F(ExecutorTest, EventsMqttNeverTookArePublishedFirstThenEachAsItComes) {
  // Stored before telemetry existed (the core's first events and these).
  executor_.emit({{"type", "a"}});
  executor_.emit({{"type", "b"}});
  const auto handed = static_cast<std::int64_t>(journal_.events.size()) - 1;
  std::vector<std::string> published;
  bool accept = true;
  executor_.publish_from(
      [&](const json& e) {
        if (accept) published.push_back(e["type"]);
        return accept;
      },
      handed);
  EXPECT_EQ(published, std::vector<std::string>{"b"});
  EXPECT_EQ(journal_.state["mqtt_event_seq"], handed + 1);
  executor_.emit({{"type", "c"}});
  EXPECT_EQ(published.back(), "c");
  // Not taken (buffer full): the mark stays where it was.
  accept = false;
  executor_.emit({{"type", "d"}});
  EXPECT_EQ(journal_.state["mqtt_event_seq"], handed + 2);
}

}  // namespace
}  // namespace hydro::app
