// The Asio edge over a REAL pseudo-terminal: a peer thread on the master end
// answers with the real codec while the Link runs its io_context here.
#include "hydro/link/link.hpp"
#include "hydro/link/serial_port.hpp"

#include "pty_peer.hpp"

#include "helpers.hpp"

#include <gtest/gtest.h>

#include <cstdlib>
#include <filesystem>

namespace hydro::link {
namespace {

using namespace std::chrono_literals;
namespace fs = std::filesystem;

using test::run_until;

class LinkOverPty : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = test::make_temp_dir("hydro-link");
    config_.port.path = (dir_ / "ttyMEGA").string();
  }
  void TearDown() override {
    link_.reset();
    peer_.reset();
    fs::remove_all(dir_);
  }
  void make(test::PtyPeer::Options options) {
    peer_ = std::make_unique<test::PtyPeer>(config_.port.path, options);
    link_ = std::make_unique<Link>(
        io_, config_,
        Link::Callbacks{[this](const HelloInfo& h, const StatusInfo&) { ups_.push_back(h); },
                        [this](const std::string& r) { downs_.push_back(r); },
                        [this](const Event& e) { events_.push_back(e); }});
  }
  void bring_up() {
    link_->start();
    ASSERT_TRUE(run_until(io_, [&] { return link_->up(); })) << link_->health().dump();
  }
  std::vector<test::Sent> frames_of(const std::string& word) const {
    std::vector<test::Sent> out;
    for (const auto& f : peer_->frames()) {
      if (f.word == word) out.push_back(f);
    }
    return out;
  }

  fs::path dir_;
  LinkConfig config_;
  boost::asio::io_context io_;
  std::unique_ptr<test::PtyPeer> peer_;
  std::unique_ptr<Link> link_;
  std::vector<HelloInfo> ups_;
  std::vector<std::string> downs_;
  std::vector<Event> events_;
};

TEST_F(LinkOverPty, UpViaBootBannerAndHelloThenHeartbeat) {
  make({.boot_on_first_hello = true});
  bring_up();
  ASSERT_EQ(ups_.size(), 1u);
  EXPECT_EQ(ups_[0].reset_cause, "EXT");
  EXPECT_EQ(ups_[0].fw, "hydro-bridge/1.0.0");
  ASSERT_EQ(events_.size(), 1u);
  EXPECT_TRUE(std::holds_alternative<BootEvent>(events_[0]));
  const auto hellos = frames_of("HELLO");
  ASSERT_EQ(hellos.size(), 2u);
  EXPECT_EQ(hellos[0].seq, hellos[1].seq);
  EXPECT_EQ(link_->health()["device"], fs::read_symlink(config_.port.path).string());
  ASSERT_TRUE(run_until(io_, [&] { return peer_->count("PING") >= 2; }));
  EXPECT_TRUE(link_->up());
  EXPECT_EQ(link_->counters().timeouts, 0);
}

TEST_F(LinkOverPty, DroppedReplyIsRetransmittedWithTheSameSeqAndExecutedOnce) {
  make({.drop_pulse_replies = 1});
  bring_up();
  std::optional<Result<PulseReply>> result;
  link_->pulse(Channel::ph_down, 651, [&](Result<PulseReply> r) { result = std::move(r); });
  ASSERT_TRUE(run_until(io_, [&] { return result.has_value(); }));
  ASSERT_TRUE(result->ok()) << result->error().message;
  EXPECT_EQ(result->value().channel, Channel::ph_down);
  EXPECT_EQ(result->value().pulse_ms, 651);
  const auto pulses = frames_of("PULSE");
  ASSERT_EQ(pulses.size(), 2u);
  EXPECT_EQ(pulses[0].seq, pulses[1].seq);
  EXPECT_EQ(peer_->pulses_executed(), 1);
  EXPECT_EQ(link_->counters().retransmits, 1);
  EXPECT_EQ(link_->counters().timeouts, 1);
}

TEST_F(LinkOverPty, UnplugTakesTheLinkDownRefusesPulsesAndReplugRelinks) {
  config_.session.backoff_min = 100ms;
  make({});
  bring_up();
  std::optional<Result<ReadResult>> read;
  link_->read(9, [&](Result<ReadResult> r) { read = std::move(r); });
  ASSERT_TRUE(run_until(io_, [&] { return read.has_value(); }));
  ASSERT_TRUE(read->ok()) << read->error().message;
  EXPECT_EQ(read->value().ph_raw, 512);
  EXPECT_EQ(read->value().tds_raw, std::nullopt);

  peer_->unplug();
  ASSERT_TRUE(run_until(io_, [&] { return !downs_.empty(); }));
  EXPECT_FALSE(link_->up());
  EXPECT_NE(downs_[0].find("/dev/pts/"), std::string::npos) << downs_[0];
  std::optional<Result<PulseReply>> pulse;
  link_->pulse(Channel::ph_up, 500, [&](Result<PulseReply> r) { pulse = std::move(r); });
  ASSERT_TRUE(run_until(io_, [&] { return pulse.has_value(); }));
  ASSERT_FALSE(pulse->ok());
  EXPECT_EQ(pulse->error().kind, Error::Kind::not_linked);
  // Let a few re-open attempts fail against the missing port.
  ASSERT_TRUE(run_until(io_, [&] { return link_->health()["last_error"].get<std::string>().find("cannot open") != std::string::npos; }));

  peer_->plug();
  ASSERT_TRUE(run_until(io_, [&] { return link_->up(); })) << link_->health().dump();
  EXPECT_EQ(ups_.size(), 2u);
  EXPECT_EQ(link_->counters().reconnects, 1);
  EXPECT_EQ(frames_of("PULSE").size(), 0u) << "the refused PULSE must never reach the firmware";
}

TEST_F(LinkOverPty, StopSendsStopThenCloses) {
  make({});
  bring_up();
  bool done = false;
  link_->stop([&] { done = true; });
  ASSERT_TRUE(run_until(io_, [&] { return done; }));
  EXPECT_EQ(peer_->count("STOP"), 1);
  EXPECT_FALSE(link_->up());
  EXPECT_EQ(link_->health()["state"], "idle");
}

TEST(SerialPort, OpenErrorsNameThePort) {
  PortSelector missing;
  missing.path = "/nonexistent/ttyACM9";
  EXPECT_EQ(open_port(missing, 115200).error,
            "cannot open /nonexistent/ttyACM9: No such file or directory");
  PortSelector usb;
  usb.usb = UsbMatch{0xffff, 0xfffe, std::nullopt};
  const std::string err = open_port(usb, 115200).error;
  EXPECT_EQ(err.rfind("no USB serial port matches usb vid=ffff pid=fffe", 0), 0u) << err;
}

}  // namespace
}  // namespace hydro::link
