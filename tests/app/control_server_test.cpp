// The control socket transport against real Unix sockets: framing, limits,
// bad input, many clients, slow and stuck clients, file mode and stale files.
#include "hydro/app/control_server.hpp"

#include "socket_client.hpp"

#include <boost/asio/steady_timer.hpp>

#include <fcntl.h>
#include <grp.h>
#include <poll.h>
#include <sys/socket.h>
#include <sys/stat.h>
#include <sys/uio.h>
#include <sys/un.h>
#include <unistd.h>

#include <gtest/gtest.h>

#include <algorithm>
#include <atomic>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <functional>
#include <future>
#include <optional>
#include <string>
#include <thread>
#include <vector>

namespace {

using hydro::apptest::Client;
using nlohmann::json;
namespace fs = std::filesystem;

// Echoes the request back as the result; "boom" throws; "big" returns `big_bytes`.
json test_handler(const json& request, std::size_t big_bytes) {
  const json id = request.is_object() && request.contains("id") ? request["id"] : json();
  if (request.is_object() && request.value("cmd", "") == "boom")
    throw std::runtime_error("kaboom");
  if (request.is_object() && request.value("cmd", "") == "work") {
    // What a `status` costs hydrod's loop, about: the reply is built on it.
    const auto until = std::chrono::steady_clock::now() + std::chrono::milliseconds(2);
    while (std::chrono::steady_clock::now() < until) {
    }
  }
  if (request.is_object() && request.value("cmd", "") == "big")
    return {{"id", id}, {"ok", true}, {"result", std::string(big_bytes, 'x')}};
  return {{"id", id}, {"ok", true}, {"result", request}};
}

class ControlServerTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() /
           ("hydro-app-sock-" + std::to_string(::getpid()) + "-" +
            ::testing::UnitTest::GetInstance()->current_test_info()->name());
    fs::remove_all(dir_);
    fs::create_directories(dir_);
    config_.path = (dir_ / "hydrod.sock").string();
  }
  void TearDown() override {
    stop();
    fs::remove_all(dir_);
  }

  void start() {
    server_ = std::make_unique<hydro::app::ControlServer>(
        io_, config_,
        [this](const json& r, hydro::app::ControlServer::Reply reply,
               const hydro::app::ControlServer::Passed& passed) {
          // "file" writes into the file passed with it, as `backup` does.
          if (r.is_object() && r.value("cmd", "") == "file") {
            if (passed) {
              const std::string text = "written by the server\n";
              EXPECT_EQ(::write(passed->get(), text.data(), text.size()),
                        static_cast<ssize_t>(text.size()));
            }
            reply(json{{"id", r["id"]}, {"ok", true}, {"result", {{"passed", passed != nullptr}}}});
            return;
          }
          // "slow" answers later, from the loop, as a history query does.
          if (r.is_object() && r.value("cmd", "") == "slow") {
            auto timer = std::make_shared<boost::asio::steady_timer>(io_, std::chrono::milliseconds(300));
            timer->async_wait([timer, r, reply](const boost::system::error_code&) {
              reply(json{{"id", r["id"]}, {"ok", true}, {"result", "slow"}});
            });
            return;
          }
          reply(test_handler(r, big_bytes_));
        });
    server_->start();
    work_.emplace(io_.get_executor());
    thread_ = std::thread([this] { io_.run(); });
  }
  void stop() {
    if (!thread_.joinable()) return;
    boost::asio::post(io_, [this] { server_->stop(); });
    work_.reset();
    thread_.join();
  }

  fs::path dir_;
  hydro::app::SocketConfig config_;
  std::size_t big_bytes_ = 100;
  boost::asio::io_context io_;
  std::optional<boost::asio::executor_work_guard<boost::asio::io_context::executor_type>> work_;
  std::unique_ptr<hydro::app::ControlServer> server_;
  std::thread thread_;
};

TEST_F(ControlServerTest, AnswersPipelinedRequestsInOrder) {
  start();
  Client c(config_.path);
  ASSERT_TRUE(c.connected());
  ASSERT_TRUE(c.send("{\"id\":1,\"cmd\":\"a\"}\n{\"id\":2,\"cmd\":\"b\"}\r\n\n  \n{\"id\":3,"));
  ASSERT_TRUE(c.send("\"cmd\":\"c\"}\n"));
  for (int id = 1; id <= 3; ++id) {
    auto r = c.reply();
    ASSERT_TRUE(r);
    EXPECT_EQ((*r)["id"], id);
    EXPECT_EQ((*r)["ok"], true);
  }
}

// A file descriptor sent with a request (SCM_RIGHTS, as `hydroctl backup`
// sends the archive's file) reaches the handler with that request only.
TEST_F(ControlServerTest, AFilePassedWithARequestReachesItsHandler) {
  start();
  const auto file = dir_ / "passed.txt";
  const int fd = ::open(file.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0600);
  ASSERT_GE(fd, 0);
  const int s = ::socket(AF_UNIX, SOCK_STREAM, 0);
  sockaddr_un addr{};
  addr.sun_family = AF_UNIX;
  std::strncpy(addr.sun_path, config_.path.c_str(), sizeof addr.sun_path - 1);
  ASSERT_EQ(::connect(s, reinterpret_cast<const sockaddr*>(&addr), sizeof addr), 0);
  std::string line = "{\"id\":1,\"cmd\":\"file\"}\n{\"id\":2,\"cmd\":\"file\"}\n";
  iovec iov{line.data(), line.size()};
  alignas(cmsghdr) char control[CMSG_SPACE(sizeof(int))] = {};
  msghdr msg{};
  msg.msg_iov = &iov;
  msg.msg_iovlen = 1;
  msg.msg_control = control;
  msg.msg_controllen = sizeof control;
  cmsghdr* c = CMSG_FIRSTHDR(&msg);
  c->cmsg_level = SOL_SOCKET;
  c->cmsg_type = SCM_RIGHTS;
  c->cmsg_len = CMSG_LEN(sizeof(int));
  std::memcpy(CMSG_DATA(c), &fd, sizeof fd);
  ASSERT_EQ(::sendmsg(s, &msg, 0), static_cast<ssize_t>(line.size()));
  ::close(fd);
  std::string got;
  char buf[512];
  while (std::count(got.begin(), got.end(), '\n') < 2) {
    const ssize_t n = ::recv(s, buf, sizeof buf, 0);
    ASSERT_GT(n, 0);
    got.append(buf, static_cast<std::size_t>(n));
  }
  ::close(s);
  const auto nl = got.find('\n');
  EXPECT_EQ(json::parse(got.substr(0, nl))["result"]["passed"], true) << got;
  EXPECT_EQ(json::parse(got.substr(nl + 1))["result"]["passed"], false) << got;
  stop();  // the server's copy of the descriptor is closed by now
  std::ifstream in(file);
  std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  EXPECT_EQ(text, "written by the server\n");
}

// A reply that comes later holds back the next request's, so replies stay
// in request order, and other clients are served meanwhile.
TEST_F(ControlServerTest, LateRepliesKeepRequestOrder) {
  start();
  Client c(config_.path);
  ASSERT_TRUE(c.send("{\"id\":1,\"cmd\":\"slow\"}\n{\"id\":2,\"cmd\":\"a\"}\n"
                     "{\"id\":3,\"cmd\":\"slow\"}\n{\"id\":4,\"cmd\":\"b\"}\n"));
  Client other(config_.path);
  ASSERT_TRUE(other.send("{\"id\":9}\n"));
  auto o = other.reply();
  ASSERT_TRUE(o);
  EXPECT_EQ((*o)["id"], 9);
  for (int id = 1; id <= 4; ++id) {
    auto r = c.reply();
    ASSERT_TRUE(r);
    EXPECT_EQ((*r)["id"], id);
  }
}

// Issue 20, item 9: 10 pipelined requests, then shutdown(SHUT_WR), got 2
// replies: EOF closed the connection with the rest still queued. One of them
// is answered later (a history query), so EOF can also come behind it.
TEST_F(ControlServerTest, AHalfCloseGetsEveryReplyBeforeTheConnectionCloses) {
  start();
  Client c(config_.path);
  std::string requests;
  for (int id = 1; id <= 10; ++id)
    requests += id == 3 ? "{\"id\":3,\"cmd\":\"slow\"}\n"
                        : "{\"id\":" + std::to_string(id) + ",\"cmd\":\"status\"}\n";
  ASSERT_TRUE(c.send(requests));
  ASSERT_TRUE(c.shutdown_write());
  for (int id = 1; id <= 10; ++id) {
    auto r = c.reply();
    ASSERT_TRUE(r) << "reply " << id << " lost";
    EXPECT_EQ((*r)["id"], id);
  }
  EXPECT_TRUE(c.closed_by_server());
}

struct BadLine {
  std::string bytes;
  std::string message_part;
};

TEST_F(ControlServerTest, BadJsonGetsAnErrorAndTheConnectionKeepsServing) {
  start();
  Client c(config_.path);
  const std::vector<BadLine> table = {
      {"{\"id\":1,\n", "invalid JSON"},
      {"not json\n", "invalid JSON"},
      {"{\"cmd\":\"x\"} trailing\n", "invalid JSON"},
      {std::string("\"\xff\xfe\"\n"), "invalid JSON"},
      // nlohmann throws out_of_range, not parse_error, for these: it escaped
      // the catch and killed hydrod.
      {"{\"id\":1e999}\n", "invalid JSON: line 1, column 11: number overflow parsing '1e999'"},
      {"{\"cmd\":\"a\",\"x\":[-1e400]}\n", "number overflow parsing '-1e400'"},
      {"{\"id\":" + std::string(1000, '[') + "\n", "nested deeper than 64 levels"},
  };
  for (const auto& bad : table) {
    ASSERT_TRUE(c.send(bad.bytes));
    auto r = c.reply();
    ASSERT_TRUE(r) << bad.bytes;
    EXPECT_EQ((*r)["ok"], false);
    EXPECT_TRUE((*r)["id"].is_null());
    EXPECT_EQ((*r)["error"]["code"], "bad_request");
    EXPECT_NE((*r)["error"]["message"].get<std::string>().find(bad.message_part),
              std::string::npos)
        << *r;
  }
  ASSERT_TRUE(c.send("{\"id\":9}\n"));
  auto r = c.reply();
  ASSERT_TRUE(r);
  EXPECT_EQ((*r)["id"], 9);
}

TEST_F(ControlServerTest, HandlerExceptionIsAnInternalError) {
  start();
  Client c(config_.path);
  ASSERT_TRUE(c.send("{\"id\":\"x\",\"cmd\":\"boom\"}\n"));
  auto r = c.reply();
  ASSERT_TRUE(r);
  EXPECT_EQ((*r)["id"], "x");
  EXPECT_EQ((*r)["error"]["code"], "internal");
  EXPECT_EQ((*r)["error"]["message"], "kaboom");
  ASSERT_TRUE(c.send("{\"id\":2}\n"));
  EXPECT_TRUE(c.reply());
}

TEST_F(ControlServerTest, LineOfExactlyTheLimitIsServedOneMoreIsRejectedAndClosed) {
  start();
  const auto limit = hydro::app::ControlServer::kMaxLineBytes;
  // {"id":1,"pad":"xxx..."}\n is exactly `limit` bytes with the newline.
  const std::string head = "{\"id\":1,\"pad\":\"", tail = "\"}";
  const std::string fits = head + std::string(limit - 1 - head.size() - tail.size(), 'x') + tail;
  ASSERT_EQ(fits.size() + 1, limit);
  Client ok(config_.path);
  ASSERT_TRUE(ok.send(fits + "\n"));
  auto r = ok.reply();
  ASSERT_TRUE(r);
  EXPECT_EQ((*r)["ok"], true);

  Client big(config_.path);
  big.send(fits + "x\n{\"id\":2}\n");
  r = big.reply();
  ASSERT_TRUE(r);
  EXPECT_EQ((*r)["error"]["code"], "bad_request");
  EXPECT_NE((*r)["error"]["message"].get<std::string>().find("4096"), std::string::npos);
  EXPECT_TRUE(big.closed_by_server());

  // A huge line with no newline at all is cut off too.
  Client flood(config_.path);
  flood.send(std::string(1 << 20, 'a'));
  r = flood.reply();
  ASSERT_TRUE(r);
  EXPECT_EQ((*r)["error"]["code"], "bad_request");

  Client after(config_.path);
  ASSERT_TRUE(after.send("{\"id\":3}\n"));
  EXPECT_TRUE(after.reply());
}

TEST_F(ControlServerTest, ServesManyClientsAtOnce) {
  start();
  constexpr int kClients = 12, kRequests = 50;
  std::vector<std::future<int>> results;
  for (int c = 0; c < kClients; ++c) {
    results.push_back(std::async(std::launch::async, [this, c] {
      Client client(config_.path);
      int good = 0;
      for (int i = 0; i < kRequests; ++i) {
        client.send(json{{"id", c * 1000 + i}}.dump() + "\n");
        auto r = client.reply();
        if (r && (*r)["id"] == c * 1000 + i) ++good;
      }
      return good;
    }));
  }
  for (auto& f : results) EXPECT_EQ(f.get(), kRequests);
}

TEST_F(ControlServerTest, StuckClientsDoNotStallOthers) {
  big_bytes_ = 256 * 1024;
  config_.max_queued_bytes = 1 << 20;
  start();
  // One client connects and never sends; one sends half a line; one floods
  // requests for big replies and never reads them.
  Client silent(config_.path);
  Client half(config_.path);
  half.send("{\"id\":");
  Client reader_less(config_.path);
  bool flood_accepted = true;
  for (int i = 0; i < 200 && flood_accepted; ++i)
    flood_accepted = reader_less.send("{\"cmd\":\"big\"}\n");
  Client normal(config_.path);
  ASSERT_TRUE(normal.send("{\"id\":5}\n"));
  auto r = normal.reply();
  ASSERT_TRUE(r);
  EXPECT_EQ((*r)["id"], 5);
  // The flooder was cut off once its queue passed the bound.
  EXPECT_TRUE(reader_less.closed_by_server());
}

// Issue 20, item 2: 16 clients pipelining `status` without reading gave
// 3.7 s of host silence (every line of a 4 kB read was answered in one go)
// and 12.7 s of status latency. Each client now gets one line a turn and a
// bounded rate, so the loop's timers and another client keep their pace.
TEST_F(ControlServerTest, PipeliningClientsThatDoNotReadCannotStallTheLoop) {
  start();
  std::atomic<long long> worst_late_us{0};
  std::atomic<bool> watching{true};
  auto timer = std::make_shared<boost::asio::steady_timer>(io_);
  std::function<void()> tick = [&, timer] {
    const auto due = std::chrono::steady_clock::now() + std::chrono::milliseconds(5);
    timer->expires_at(due);
    timer->async_wait([&, due](const boost::system::error_code& ec) {
      if (ec || !watching) return;
      const auto late = std::chrono::duration_cast<std::chrono::microseconds>(
                            std::chrono::steady_clock::now() - due)
                            .count();
      worst_late_us = std::max<long long>(worst_late_us, late);
      tick();
    });
  };
  boost::asio::post(io_, tick);
  std::vector<std::unique_ptr<Client>> flooders;
  std::string lines;
  for (int i = 0; i < 250; ++i) lines += "{\"cmd\":\"work\"}\n";
  for (int c = 0; c < config_.max_clients - 1; ++c) {
    flooders.push_back(std::make_unique<Client>(config_.path));
    ASSERT_TRUE(flooders.back()->send(lines));
  }
  std::this_thread::sleep_for(std::chrono::milliseconds(300));
  Client probe(config_.path);
  const auto asked = std::chrono::steady_clock::now();
  ASSERT_TRUE(probe.send("{\"id\":1,\"cmd\":\"work\"}\n"));
  auto r = probe.reply();
  const auto latency = std::chrono::steady_clock::now() - asked;
  ASSERT_TRUE(r);
  EXPECT_EQ((*r)["id"], 1);
  std::this_thread::sleep_for(std::chrono::milliseconds(700));
  watching = false;
  // The cancelled wait runs before `stopped` is set: nothing on the loop
  // touches this test's locals after it returns.
  std::promise<void> stopped;
  boost::asio::post(io_, [&, timer] {
    timer->cancel();
    boost::asio::post(io_, [&] { stopped.set_value(); });
  });
  stopped.get_future().wait();
  // Without the bounds: about 7 s and 0.5 s (each 4 kB read answered in one
  // go, and one new connection accepted per turn of the loop). Issue 20's
  // goal is no stall over 100 ms; the bound leaves a loaded machine room.
  EXPECT_LT(latency, std::chrono::milliseconds(1000));
  EXPECT_LT(worst_late_us.load(), 250'000);
}

TEST_F(ControlServerTest, IdleClientIsDisconnected) {
  config_.idle_timeout_s = 1;
  start();
  Client idle(config_.path);
  ASSERT_TRUE(idle.send("{\"id\":1}\n"));
  EXPECT_TRUE(idle.reply());
  EXPECT_TRUE(idle.closed_by_server(15000));
}

// A byte every 300 ms keeps resetting the idle timer; the line deadline
// still cuts the client off, with the reason, and others are served.
TEST_F(ControlServerTest, TricklingClientIsCutOffAtTheLineDeadline) {
  config_.idle_timeout_s = 30;
  config_.line_timeout_s = 1;
  start();
  Client trickler(config_.path);
  const auto started = std::chrono::steady_clock::now();
  std::optional<json> r;
  for (char c : std::string("{\"id\":1,\"cmd\":\"status\"           ")) {
    if (!trickler.send(std::string(1, c))) break;
    std::this_thread::sleep_for(std::chrono::milliseconds(300));
    if (std::chrono::steady_clock::now() - started > std::chrono::seconds(2)) break;
  }
  r = trickler.reply();
  ASSERT_TRUE(r);
  EXPECT_EQ((*r)["error"]["code"], "bad_request");
  EXPECT_NE((*r)["error"]["message"].get<std::string>().find(
                "request line not completed within 1 s of its first byte"),
            std::string::npos)
      << *r;
  EXPECT_TRUE(trickler.closed_by_server());
  // A client that completes each line in time is never cut off.
  Client normal(config_.path);
  for (int id = 0; id < 3; ++id) {
    ASSERT_TRUE(normal.send("{\"id\":"));
    std::this_thread::sleep_for(std::chrono::milliseconds(600));
    ASSERT_TRUE(normal.send(std::to_string(id) + "}\n"));
    auto ok = normal.reply();
    ASSERT_TRUE(ok);
    EXPECT_EQ((*ok)["id"], id);
  }
}

TEST_F(ControlServerTest, ClientsBeyondTheLimitAreRefused) {
  config_.max_clients = 2;
  start();
  Client a(config_.path), b(config_.path);
  ASSERT_TRUE(a.send("{\"id\":1}\n"));
  ASSERT_TRUE(b.send("{\"id\":2}\n"));
  ASSERT_TRUE(a.reply());
  ASSERT_TRUE(b.reply());
  Client c(config_.path);
  auto r = c.reply();
  ASSERT_TRUE(r);
  EXPECT_EQ((*r)["error"]["code"], "refused");
  EXPECT_NE((*r)["error"]["message"].get<std::string>().find("too many clients"),
            std::string::npos);
  EXPECT_TRUE(c.closed_by_server());
}

TEST_F(ControlServerTest, SocketFileHasConfiguredModeAndGroupAndIsRemovedOnStop) {
  const group* dialout = ::getgrnam("dialout");
  ASSERT_NE(dialout, nullptr);
  const gid_t gid = dialout->gr_gid;
  config_.mode = 0660;
  config_.group = "dialout";
  start();
  struct stat st {};
  ASSERT_EQ(::stat(config_.path.c_str(), &st), 0);
  EXPECT_TRUE(S_ISSOCK(st.st_mode));
  EXPECT_EQ(st.st_mode & 0777, 0660u);
  EXPECT_EQ(st.st_gid, gid);
  stop();
  EXPECT_FALSE(fs::exists(config_.path));
}

TEST_F(ControlServerTest, UnknownGroupIsAClearError) {
  config_.group = "no-such-group-hydro";
  hydro::app::ControlServer server(io_, config_,
                                   [](const json& r, hydro::app::ControlServer::Reply reply,
                                      const hydro::app::ControlServer::Passed&) { reply(r); });
  try {
    server.start();
    FAIL() << "start() accepted an unknown group";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("no-such-group-hydro"), std::string::npos) << e.what();
  }
}

TEST_F(ControlServerTest, StaleSocketFileIsReplaced) {
  {
    // A socket file left behind by a daemon that died without unlinking it.
    const int fd = ::socket(AF_UNIX, SOCK_STREAM, 0);
    sockaddr_un addr{};
    addr.sun_family = AF_UNIX;
    std::strncpy(addr.sun_path, config_.path.c_str(), sizeof(addr.sun_path) - 1);
    ASSERT_EQ(::bind(fd, reinterpret_cast<sockaddr*>(&addr), sizeof(addr)), 0);
    ::close(fd);
  }
  ASSERT_TRUE(fs::exists(config_.path));
  start();
  Client c(config_.path);
  ASSERT_TRUE(c.send("{\"id\":1}\n"));
  EXPECT_TRUE(c.reply());
}

TEST_F(ControlServerTest, RefusesToStealALiveSocketOrRemoveAFile) {
  start();
  boost::asio::io_context other_io;
  hydro::app::ControlServer second(other_io, config_,
                                   [](const json& r, hydro::app::ControlServer::Reply reply,
                                      const hydro::app::ControlServer::Passed&) { reply(r); });
  EXPECT_THROW(second.start(), std::runtime_error);
  // The first server still serves.
  Client c(config_.path);
  ASSERT_TRUE(c.send("{\"id\":1}\n"));
  EXPECT_TRUE(c.reply());

  auto file_config = config_;
  file_config.path = (dir_ / "not-a-socket").string();
  std::ofstream(file_config.path) << "precious";
  hydro::app::ControlServer third(other_io, file_config,
                                  [](const json& r, hydro::app::ControlServer::Reply reply,
                                     const hydro::app::ControlServer::Passed&) { reply(r); });
  EXPECT_THROW(third.start(), std::runtime_error);
  EXPECT_TRUE(fs::exists(file_config.path));
}

}  // namespace
