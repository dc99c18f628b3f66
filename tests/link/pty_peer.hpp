#pragma once
// A stand-in for the Mega on the far side of a REAL pseudo-terminal, run in
// its own thread and speaking the protocol with the real codec. Its slave end
// is reached through a symlink (as mega-sim exposes its port), so "unplug" and
// "plug" can re-create the pty while the daemon keeps one configured path.
#include "hydro/protocol/codec.h"

#include "frames.hpp"
#include "helpers.hpp"

#include <fcntl.h>
#include <poll.h>
#include <pty.h>
#include <termios.h>
#include <unistd.h>

#include <atomic>
#include <filesystem>
#include <mutex>
#include <stdexcept>
#include <thread>

namespace hydro::link::test {

class PtyPeer {
 public:
  struct Options {
    bool boot_on_first_hello = false;  // imitate the reset on open: first HELLO lost, then BOOT
    int drop_pulse_replies = 0;        // execute, but do not answer, this many PULSE frames
  };

  PtyPeer(std::filesystem::path link, Options options) : link_(std::move(link)), options_(options) {
    plug();
  }
  ~PtyPeer() { unplug(); }

  // Creates a fresh pty and points the symlink at it.
  void plug() {
    int master = -1;
    int slave = -1;
    char name[256];
    if (::openpty(&master, &slave, name, nullptr, nullptr) != 0) throw std::runtime_error("openpty");
    termios t{};
    ::tcgetattr(slave, &t);
    ::cfmakeraw(&t);  // no echo before the link configures its end
    ::tcsetattr(slave, TCSANOW, &t);
    point_symlink(link_, name);
    master_ = master;
    slave_ = slave;
    hello_seen_ = false;
    running_ = true;
    thread_ = std::thread([this] { loop(); });
  }
  // Closes both ends: the link's reads fail with EIO, as on a pulled USB cable.
  void unplug() {
    if (!running_) return;
    running_ = false;
    thread_.join();
    ::close(master_);
    ::close(slave_);
    std::filesystem::remove(link_);
  }

  std::vector<Sent> frames() const {
    std::lock_guard<std::mutex> lock(mutex_);
    return frames_;
  }
  int count(const std::string& word) const {
    int n = 0;
    for (const auto& f : frames()) n += f.word == word ? 1 : 0;
    return n;
  }
  int pulses_executed() const { return pulses_executed_; }

 private:
  void loop() {
    protocol::LineAssembler assembler;
    while (running_) {
      pollfd p{master_, POLLIN, 0};
      if (::poll(&p, 1, 10) <= 0 || (p.revents & POLLIN) == 0) continue;
      char buf[256];
      const ssize_t n = ::read(master_, buf, sizeof buf);
      if (n <= 0) continue;
      for (ssize_t i = 0; i < n; ++i) {
        if (assembler.feed(buf[i]) == protocol::LineAssembler::Result::line) {
          handle(parse_sent(std::string(assembler.data(), assembler.size()) + "\n"));
        }
      }
    }
  }

  void send(const std::string& line) {
    std::size_t off = 0;
    while (off < line.size()) {
      const ssize_t w = ::write(master_, line.data() + off, line.size() - off);
      if (w <= 0) return;
      off += static_cast<std::size_t>(w);
    }
  }

  void handle(const Sent& f) {
    if (!f.valid) {
      send(framed("? NAK crc"));
      return;
    }
    {
      std::lock_guard<std::mutex> lock(mutex_);
      frames_.push_back(f);
    }
    if (f.word == "HELLO") {
      last_seq_ = 0;  // HELLO resets the duplicate memory and always executes
      if (options_.boot_on_first_hello && !hello_seen_) {
        hello_seen_ = true;
        send(event("BOOT fw=hydro-bridge/1.0.0 proto=2 reset=EXT"));
        return;
      }
      send(reply(f.seq, hello_fields(kProto, options_.boot_on_first_hello ? "EXT" : "POWER")));
      return;
    }
    if (f.seq == last_seq_) {  // a retransmission: the stored reply, not a second execution
      send(last_reply_);
      return;
    }
    std::string rest = "OK " + f.word;
    if (f.word == "PULSE") {
      ++pulses_executed_;
      rest += " ch=" + f.args.at(0) + " ms=" + f.args.at(1);
    } else if (f.word == "STATUS") {
      rest = status_fields();
    } else if (f.word == "PING") {
      rest += " up_ms=1000";
    } else if (f.word == "READ") {
      rest += " ph=512 tds=NA temp=300 echo_us=1450 n=" + f.args.at(0);
    }
    last_seq_ = f.seq;
    last_reply_ = reply(f.seq, rest);
    if (f.word == "PULSE" && options_.drop_pulse_replies > 0) {
      --options_.drop_pulse_replies;
      return;
    }
    send(last_reply_);
  }

  std::filesystem::path link_;
  Options options_;
  int master_ = -1;
  int slave_ = -1;
  std::thread thread_;
  std::atomic<bool> running_{false};
  bool hello_seen_ = false;
  std::uint16_t last_seq_ = 0;
  std::string last_reply_;
  std::atomic<int> pulses_executed_{0};
  mutable std::mutex mutex_;
  std::vector<Sent> frames_;
};

}  // namespace hydro::link::test
