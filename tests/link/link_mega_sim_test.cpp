// The Link against the REAL firmware running in mega-sim over its pty.
#include "hydro/link/link.hpp"
#include "hydro/simtest/mega_sim.hpp"

#include "helpers.hpp"

#include <gtest/gtest.h>

#include <cstdlib>
#include <filesystem>

namespace hydro::link {
namespace {

using namespace std::chrono_literals;
namespace fs = std::filesystem;

using test::run_until;

class LinkOnMegaSim : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = test::make_temp_dir("hydro-link-sim");
    // Our own stable path to the sim's pty, as /dev/serial/by-id is to a Mega.
    config_.port.path = (dir_ / "ttyMEGA").string();
    start_sim();
    link_ = std::make_unique<Link>(
        io_, config_,
        Link::Callbacks{[this](const HelloInfo& h, const StatusInfo& s) { ups_.emplace_back(h, s); },
                        [this](const std::string& r) { downs_.push_back(r); },
                        [this](const Event& e) { events_.push_back(e); }});
    link_->start();
    ASSERT_TRUE(run_until(io_, [&] { return link_->up(); })) << link_->health().dump() << sim_->log();
  }
  void TearDown() override {
    if (link_) {
      bool stopped = false;
      link_->stop([&] { stopped = true; });
      run_until(io_, [&] { return stopped; });
    }
    link_.reset();
    sim_.reset();
    fs::remove_all(dir_);
  }
  void start_sim() {
    sim_ = std::make_unique<simtest::MegaSim>(simtest::MegaSimOptions().with_speed(1));
    test::point_symlink(config_.port.path, sim_->pty_path());
  }
  Result<ReadResult> read() {
    std::optional<Result<ReadResult>> r;
    link_->read(9, [&](Result<ReadResult> x) { r = std::move(x); });
    EXPECT_TRUE(run_until(io_, [&] { return r.has_value(); }));
    return r.value_or(Result<ReadResult>(Error{Error::Kind::protocol, {}, "no reply", false}));
  }

  fs::path dir_;
  LinkConfig config_;
  boost::asio::io_context io_;
  std::unique_ptr<simtest::MegaSim> sim_;
  std::unique_ptr<Link> link_;
  std::vector<std::pair<HelloInfo, StatusInfo>> ups_;
  std::vector<std::string> downs_;
  std::vector<Event> events_;
};

TEST_F(LinkOnMegaSim, HandshakeReportsTheFirmware) {
  ASSERT_EQ(ups_.size(), 1u);
  const HelloInfo& h = ups_[0].first;
  EXPECT_EQ(h.fw.rfind("hydro-bridge/", 0), 0u) << h.fw;
  EXPECT_EQ(h.proto, wire::kProtocolVersion);
  EXPECT_EQ(h.max_ms(Channel::ph_up), static_cast<int>(protocol::max_pulse_ms(Channel::ph_up)));
  EXPECT_EQ(h.relays, RelayPolarity::active_high);
  EXPECT_FALSE(ups_[0].second.failsafe);
  EXPECT_EQ(link_->counters().crc_errors, 0);
}

TEST_F(LinkOnMegaSim, ReadFollowsThePlant) {
  sim_->control({{"cmd", "set"}, {"ph", 4.0}});
  const auto acid = read();
  sim_->control({{"cmd", "set"}, {"ph", 8.0}});
  const auto alkaline = read();
  ASSERT_TRUE(acid.ok()) << acid.error().message;
  ASSERT_TRUE(alkaline.ok()) << alkaline.error().message;
  ASSERT_TRUE(acid->ph_raw && alkaline->ph_raw);
  EXPECT_GT(*alkaline->ph_raw, *acid->ph_raw) << "SEN0161: a higher pH reads a higher voltage";
  EXPECT_TRUE(acid->tds_raw.has_value());
  EXPECT_TRUE(acid->echo_us.has_value());
  EXPECT_EQ(acid->samples, 9);

  sim_->control({{"cmd", "fault"}, {"sonar", "no_echo"}});
  const auto blind = read();
  ASSERT_TRUE(blind.ok()) << blind.error().message;
  EXPECT_EQ(blind->echo_us, std::nullopt) << "no echo must read as NA, never 0";
}

TEST_F(LinkOnMegaSim, PulseRunsAndReportsDone) {
  std::optional<Result<PulseReply>> pulse;
  link_->pulse(Channel::ph_up, 300, [&](Result<PulseReply> r) { pulse = std::move(r); });
  ASSERT_TRUE(run_until(io_, [&] { return pulse.has_value(); }));
  ASSERT_TRUE(pulse->ok()) << pulse->error().message;
  const DoneEvent* done = nullptr;
  ASSERT_TRUE(run_until(io_, [&] {
    for (const auto& e : events_) {
      if (const auto* d = std::get_if<DoneEvent>(&e)) done = d;
    }
    return done != nullptr;
  }));
  EXPECT_EQ(done->channel, Channel::ph_up);
  EXPECT_NEAR(done->pulse_ms, 300, 2);
  EXPECT_EQ(done->end, protocol::PulseEnd::timer);
  EXPECT_NEAR(sim_->state()["on_time_ms"]["ph_up"].get<double>(), 300.0, 2.0);

  // Over the cap: refused before anything is sent.
  std::optional<Result<PulseReply>> over;
  link_->pulse(Channel::ph_up, 3001, [&](Result<PulseReply> r) { over = std::move(r); });
  ASSERT_TRUE(run_until(io_, [&] { return over.has_value(); }));
  ASSERT_FALSE(over->ok());
  EXPECT_EQ(over->error().code, "cap");
}

TEST_F(LinkOnMegaSim, SimGoneTakesTheLinkDownAndARestartReconnects) {
  sim_.reset();  // mega-sim exits: its pty disappears, as on a pulled cable
  ASSERT_TRUE(run_until(io_, [&] { return !downs_.empty(); }));
  EXPECT_FALSE(link_->up());
  std::optional<Result<PulseReply>> pulse;
  link_->pulse(Channel::ph_up, 300, [&](Result<PulseReply> r) { pulse = std::move(r); });
  ASSERT_TRUE(run_until(io_, [&] { return pulse.has_value(); }));
  EXPECT_EQ(pulse->error().kind, Error::Kind::not_linked);

  start_sim();
  ASSERT_TRUE(run_until(io_, [&] { return link_->up(); })) << link_->health().dump();
  EXPECT_EQ(ups_.size(), 2u);
  EXPECT_EQ(link_->counters().reconnects, 1);
  EXPECT_DOUBLE_EQ(sim_->state()["on_time_ms"]["ph_up"].get<double>(), 0.0)
      << "the refused PULSE must not reach the new firmware";
  const auto r = read();
  EXPECT_TRUE(r.ok()) << r.error().message;
}

}  // namespace
}  // namespace hydro::link
