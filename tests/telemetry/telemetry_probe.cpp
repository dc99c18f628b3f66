// A process holding one Telemetry, driven by JSON lines on stdin, so tests can
// kill -9 it (last will, restart during an outage). Lines in:
//   {"state":{...}}  {"event":{...}}  {"health":true}  {"stop":true}
// Lines out: {"handled":<request>} for every command reaching the handler,
// {"health":<health()>} in answer to a health line.
#include "hydro/common/config_reader.hpp"
#include "hydro/telemetry/telemetry.hpp"

#include <utility>

#include <boost/asio/executor_work_guard.hpp>
#include <boost/asio/post.hpp>

#include <iostream>
#include <mutex>
#include <thread>

int main(int argc, char** argv) {
  if (argc != 3) {
    std::cerr << "usage: telemetry_probe CONFIG.json STATE_DIR\n";
    return 2;
  }
  const auto root = hydro::config::load_json_file(argv[1]);
  hydro::config::Issues issues;
  hydro::config::ObjectReader r(&root, "", issues);
  auto cfg = hydro::telemetry::parse_telemetry_config(r.object("mqtt"), r.object("blynk"), issues);
  if (!issues.ok()) {
    std::cerr << issues.str() << "\n";
    return 2;
  }
  std::mutex out_mu;
  auto emit = [&](const nlohmann::json& j) {
    std::lock_guard lk(out_mu);
    std::cout << j.dump() << std::endl;
  };
  boost::asio::io_context io;
  auto guard = boost::asio::make_work_guard(io);
  hydro::telemetry::Telemetry tel(io, std::move(cfg), argv[2], [&](const nlohmann::json& req) {
    emit({{"handled", req}});
    return nlohmann::json{{"id", req["id"]}, {"ok", true}, {"result", nlohmann::json::object()}};
  });
  tel.start();
  std::thread input([&] {
    std::string line;
    while (std::getline(std::cin, line)) {
      auto j = nlohmann::json::parse(line);
      boost::asio::post(io, [&, j] {
        if (j.contains("state")) tel.publish_state(j["state"]);
        if (j.contains("event")) tel.publish_event(j["event"]);
        if (j.contains("health")) emit({{"health", tel.health()}});
        if (j.contains("stop")) {
          tel.stop();
          guard.reset();
          io.stop();
        }
      });
      if (j.contains("stop")) return;
    }
  });
  io.run();
  input.join();
  return 0;
}
