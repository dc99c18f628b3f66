// hydroctl and one hydrod per reservoir (docs/packaging.md): `-i NAME` and
// $HYDROCTL_INSTANCE reach hydrod@NAME's socket (real sockets, one server per
// instance, side by side), `ports` names the daemon whose config selects a
// port, and hydrod@.service runs each instance in the directories
// hydro/common/instance.hpp names.
#include <filesystem>
#include <fstream>
#include <sstream>

#include <gtest/gtest.h>

#include "hydro/common/instance.hpp"
#include "instance.hpp"
#include "test_server.hpp"

namespace hydro::cli::test {
namespace {

namespace fs = std::filesystem;

std::optional<std::string> pause_ok(const json& req) { return ok_reply(req, {{"paused", true}}); }

void write(const std::string& path, const std::string& text) { std::ofstream(path) << text; }

// Two instances side by side, each on its own socket below one runtime dir.
struct TwoInstances {
  TempDir run;
  std::unique_ptr<TestServer> east, west;
  TwoInstances() {
    fs::create_directories(run.file("east"));
    fs::create_directories(run.file("west"));
    east = std::make_unique<TestServer>(instance::socket_path("east", run.path()), pause_ok);
    west = std::make_unique<TestServer>(instance::socket_path("west", run.path()), pause_ok);
  }
};

TEST(InstanceOption, ReachesThatInstancesSocket) {
  TwoInstances rig;
  struct Case {
    std::vector<std::string> args;
    std::string env_instance;  // $HYDROCTL_INSTANCE
    std::string env_socket;    // $HYDROCTL_SOCKET: "east" for east's socket
    std::string expected;      // the instance that gets the request
  };
  const std::string east_sock = rig.east->path();
  const std::vector<Case> cases = {
      {{"-i", "east", "pause"}, "", "", "east"},
      {{"--instance", "west", "pause"}, "", "", "west"},
      {{"--instance=east", "pause"}, "", "", "east"},
      {{"-i=west", "--timeout", "2", "pause"}, "", "", "west"},
      {{"pause", "-i", "east"}, "", "", "east"},  // after the command too
      {{"pause"}, "west", "", "west"},             // the environment
      {{"-i", "east", "pause"}, "west", "", "east"},  // the command line beats it
      {{"--socket", east_sock, "pause"}, "west", "", "east"},
      {{"pause"}, "west", "east", "west"},  // an instance beats $HYDROCTL_SOCKET
      {{"pause"}, "", "east", "east"},
  };
  std::size_t east_seen = 0, west_seen = 0;
  for (const auto& c : cases) {
    SCOPED_TRACE(testing::PrintToString(c.args) + " HYDROCTL_INSTANCE=" + c.env_instance +
                 " HYDROCTL_SOCKET=" + c.env_socket);
    const auto r = run_cli(c.args, c.env_socket == "east" ? east_sock : "/nonexistent/hydrod.sock",
                           "UTC", [&](Context& ctx) {
                             ctx.runtime_dir = rig.run.path();
                             ctx.instance = c.env_instance;
                           });
    EXPECT_EQ(r.code, kOk) << r.err;
    (c.expected == "east" ? east_seen : west_seen) += 1;
    EXPECT_EQ(rig.east->requests().size(), east_seen);
    EXPECT_EQ(rig.west->requests().size(), west_seen);
  }
}

// Issue 25: `status --all` is one line per hydrod on the machine: a running
// instance with no config here (east), one with a config that is not running
// (north), and the plain hydrod's config.
TEST(StatusAll, OneLinePerHydrodRunningOrNot) {
  TempDir run, etc;
  fs::create_directories(run.file("east"));
  TestServer east(instance::socket_path("east", run.path()), [](const json& req) -> std::optional<std::string> {
    return ok_reply(req, {{"ph", 5.91}, {"tds_ppm", 812.4}, {"volume_l", 19.96}, {"paused", false},
                          {"cycle", {{"state", "mixing"}}}, {"alarms", json::array({{{"id", 1}}})},
                          {"link", {{"up", true}}}});
  });
  write(etc.file("north.json"), "{}");
  write(etc.file("hydroctl.json"), "{}");
  const auto dirs = [&](Context& ctx) {
    ctx.runtime_dir = run.path();
    ctx.config_dir = etc.path();
  };
  const auto r = run_cli({"status", "--all"}, "/nonexistent", "UTC", dirs);
  ASSERT_EQ(r.code, kOk) << r.err;
  std::istringstream lines(r.out);
  std::vector<std::string> rows;
  for (std::string l; std::getline(lines, l);) rows.push_back(l);
  ASSERT_EQ(rows.size(), 4u) << r.out;
  EXPECT_EQ(rows[1].rfind("hydrod ", 0), 0u) << rows[1];
  EXPECT_NE(rows[1].find("not answering: cannot connect"), std::string::npos) << rows[1];
  EXPECT_EQ(rows[2].rfind("hydrod@east ", 0), 0u) << rows[2];
  for (const char* v : {"5.91", "812", "20.0", "mixing", "1", "up"})
    EXPECT_NE(rows[2].find(v), std::string::npos) << v << " in " << rows[2];
  EXPECT_EQ(rows[3].rfind("hydrod@north ", 0), 0u) << rows[3];
  EXPECT_NE(rows[3].find("not answering"), std::string::npos) << rows[3];

  const auto j = run_cli({"status", "--all", "--json"}, "/nonexistent", "UTC", dirs);
  ASSERT_EQ(j.code, kOk) << j.err;
  const auto all = json::parse(j.out);
  ASSERT_EQ(all.size(), 3u);
  EXPECT_EQ(all[1]["unit"], "hydrod@east");
  EXPECT_EQ(all[1]["status"]["ph"], 5.91);
  EXPECT_TRUE(all[2].contains("error"));
  EXPECT_EQ(run_cli({"status", "--all", "--watch"}, "/nonexistent", "UTC", dirs).code, kUsage);
}

TEST(InstanceOption, BadNamesAreUsageErrorsAndAStoppedInstanceIsUnreachable) {
  TempDir run;
  const auto with_run = [&](const std::string& env) {
    return [&run, env](Context& ctx) {
      ctx.runtime_dir = run.path();
      ctx.instance = env;
    };
  };
  for (const std::string& name : std::vector<std::string>{"../etc", "a.b", "a/b", "", std::string(65, 'x')}) {
    SCOPED_TRACE(name);
    const auto r = run_cli({"-i", name, "status"}, "/nonexistent", "UTC", with_run(""));
    EXPECT_EQ(r.code, kUsage);
    EXPECT_NE(r.err.find("instance name must be 1-64 characters of A-Z a-z 0-9 _ -"),
              std::string::npos) << r.err;
  }
  const auto env = run_cli({"status"}, "/nonexistent", "UTC", with_run("no/such"));
  EXPECT_EQ(env.code, kUsage);
  EXPECT_NE(env.err.find("HYDROCTL_INSTANCE: instance name must be"), std::string::npos) << env.err;
  const auto missing = run_cli({"-i"}, "/nonexistent", "UTC", with_run(""));
  EXPECT_EQ(missing.code, kUsage);
  EXPECT_NE(missing.err.find("-i: missing value"), std::string::npos) << missing.err;
  // hydrod@north is not running: its socket is named.
  const auto stopped = run_cli({"-i", "north", "status"}, "/nonexistent", "UTC", with_run(""));
  EXPECT_EQ(stopped.code, kUnreachable);
  EXPECT_NE(stopped.err.find(run.path() + "/north/hydrod.sock"), std::string::npos) << stopped.err;
}

TEST(InstancePorts, NamesTheDaemonWhoseConfigSelectsAPort) {
  TempDir etc;
  // A by-id style link to a device, as udev makes them.
  write(etc.file("ttyACM1"), "");
  fs::create_symlink(etc.file("ttyACM1"), etc.file("usb-Arduino_Mega_2560_E1-if00"));
  write(etc.file("hydroctl.json"), R"({"serial": {"port": "/dev/ttyACM0"}})");
  write(etc.file("east.json"),
        R"({"serial": {"port": ")" + etc.file("usb-Arduino_Mega_2560_E1-if00") + R"("}})");
  write(etc.file("west.json"), R"({"serial": {"usb": {"vid": "2341", "pid": "0042", "serial": "W1"}}})");
  write(etc.file("south.json"), R"({"serial": {"port": "/dev/ttyUSB7"}})");
  write(etc.file("broken.json"), R"({"serial": )");
  write(etc.file("noserial.json"), R"({"state_dir": "/var/lib/hydroctl"})");
  write(etc.file("hydroctl.json.dpkg-old"), R"({"serial": {"port": "/dev/ttyACM0"}})");
  write(etc.file("not.an.instance.json"), R"({"serial": {"port": "/dev/ttyACM0"}})");

  const auto daemons = configured_daemons(etc.path());
  std::vector<std::string> units;
  for (const auto& d : daemons) units.push_back(d.unit);
  EXPECT_EQ(units, (std::vector<std::string>{"hydrod", "hydrod@broken", "hydrod@east",
                                             "hydrod@noserial", "hydrod@south", "hydrod@west"}));

  const auto port = [](std::string path, std::optional<std::uint16_t> vid, std::string serial) {
    link::PortInfo p;
    p.path = std::move(path);
    p.usb_vid = vid;
    p.usb_pid = vid ? std::optional<std::uint16_t>(0x0042) : std::nullopt;
    p.serial = std::move(serial);
    return p;
  };
  struct Case {
    link::PortInfo port;
    std::vector<std::string> users;
  };
  const std::vector<Case> cases = {
      {port("/dev/ttyACM0", std::nullopt, ""), {"hydrod"}},
      {port(etc.file("ttyACM1"), std::nullopt, ""), {"hydrod@east"}},  // through the link
      {port("/dev/ttyACM2", 0x2341, "W1"), {"hydrod@west"}},            // by USB ids
      {port("/dev/ttyACM3", 0x2341, "OTHER"), {}},
      {port("/dev/ttyS0", std::nullopt, ""), {}},
  };
  std::vector<link::PortInfo> present;
  for (const auto& c : cases) {
    SCOPED_TRACE(c.port.path);
    EXPECT_EQ(users_of(c.port, daemons), c.users);
    present.push_back(c.port);
  }

  // Named after the table: the port that is absent and the configs whose
  // port cannot be known.
  std::ostringstream notes;
  print_unmatched(present, daemons, notes);
  const std::string text = notes.str();
  EXPECT_NE(text.find("hydrod@south (" + etc.file("south.json") + "): /dev/ttyUSB7 is not present"),
            std::string::npos) << text;
  EXPECT_NE(text.find("hydrod@broken (" + etc.file("broken.json") + "): port unknown: "),
            std::string::npos) << text;
  EXPECT_NE(text.find("hydrod@noserial (" + etc.file("noserial.json") + "): port unknown: serial"),
            std::string::npos) << text;
  EXPECT_EQ(text.find("hydrod@east"), std::string::npos) << text;
  EXPECT_EQ(text.find("hydrod@west"), std::string::npos) << text;
}

// `config check` reports what the daemon reading the file would run:
// hydrod@NAME's mqtt.device_id defaults to NAME (hydrod --instance NAME).
TEST(InstanceConfigCheck, ChecksTheFileAsTheInstanceThatReadsIt) {
  TempDir etc, elsewhere;
  const std::string plain = R"({"serial": {"port": "/dev/ttyACM0"}, "mqtt": {"enabled": false}})";
  write(etc.file("hydroctl.json"), plain);
  write(etc.file("east.json"), plain);
  write(etc.file("own-id.json"), R"({"serial": {"port": "/dev/ttyACM0"}, "mqtt": {"device_id": "tank9"}})");
  write(etc.file("not.an.instance.json"), plain);
  write(elsewhere.file("west.json"), plain);
  fs::create_directories(etc.file("sub"));
  fs::create_symlink(etc.file("east.json"), elsewhere.file("link.json"));
  struct Case {
    std::vector<std::string> args;
    std::string env_instance;  // $HYDROCTL_INSTANCE
    std::string device_id;     // "": checked as the plain hydrod (no "as hydrod@" line)
    std::string instance;
  };
  const std::vector<Case> cases = {
      {{"config", "check", etc.file("hydroctl.json")}, "", "", ""},  // hydrod.service's file
      {{"config", "check", etc.file("east.json")}, "", "east", "east"},
      {{"config", "check", etc.file("sub/../east.json")}, "", "east", "east"},
      {{"config", "check", elsewhere.file("link.json")}, "", "east", "east"},  // the link's target
      {{"config", "check", etc.file("own-id.json")}, "", "tank9", "own-id"},  // the file's id wins
      {{"config", "check", etc.file("not.an.instance.json")}, "", "", ""},
      {{"config", "check", elsewhere.file("west.json")}, "", "", ""},  // not in the config dir
      {{"-i", "west", "config", "check", elsewhere.file("west.json")}, "", "west", "west"},
      {{"config", "check", elsewhere.file("west.json"), "--instance", "north"}, "", "north", "north"},
      {{"-i", "west", "config", "check", etc.file("east.json")}, "", "west", "west"},  // -i first
      {{"config", "check", elsewhere.file("west.json")}, "south", "south", "south"},  // then the env
      {{"config", "check", etc.file("east.json")}, "south", "east", "east"},  // the name beats the env
      {{"config", "check", etc.file("hydroctl.json")}, "south", "", ""},
  };
  for (const auto& c : cases) {
    SCOPED_TRACE(testing::PrintToString(c.args) + " HYDROCTL_INSTANCE=" + c.env_instance);
    const auto r = run_cli(c.args, "/nonexistent", "UTC", [&](Context& ctx) {
      ctx.config_dir = etc.path();
      ctx.instance = c.env_instance;
    });
    ASSERT_EQ(r.code, kOk) << r.err;
    const auto as = r.out.find("as hydrod@");
    if (c.instance.empty()) {
      EXPECT_EQ(as, std::string::npos) << r.out;
      continue;
    }
    EXPECT_EQ(r.out.substr(as), "as hydrod@" + c.instance + ": mqtt.device_id " + c.device_id +
                                    ", state " + instance::state_dir(c.instance) + ", socket " +
                                    instance::socket_path(c.instance) + "\n");
  }
  // The refusal names the instance; a bad -i name is a usage error.
  write(etc.file("bad.json"), R"({"serial": {"baud": -1}})");
  const auto bad = run_cli({"config", "check", etc.file("bad.json")}, "/nonexistent", "UTC",
                           [&](Context& ctx) { ctx.config_dir = etc.path(); });
  EXPECT_EQ(bad.code, kFailed);
  EXPECT_NE(bad.err.find("serial.baud"), std::string::npos) << bad.err;
  EXPECT_NE(bad.err.find("hydrod@bad would refuse this file"), std::string::npos) << bad.err;
  const auto usage = run_cli({"-i", "a/b", "config", "check", etc.file("east.json")}, "/nonexistent");
  EXPECT_EQ(usage.code, kUsage) << usage.err;
}

std::string read_unit(const std::string& path) {
  std::ifstream in(path);
  std::ostringstream text;
  text << in.rdbuf();
  return text.str();
}

// Every line `key=...` of a unit.
std::vector<std::string> values(const std::string& unit, const std::string& key) {
  std::vector<std::string> out;
  std::istringstream lines(unit);
  for (std::string line; std::getline(lines, line);)
    if (line.rfind(key + "=", 0) == 0) out.push_back(line.substr(key.size() + 1));
  return out;
}

TEST(InstanceUnit, TheTemplateRunsEachInstanceInTheDirectoriesHydrodTakes) {
  const std::string tmpl = read_unit(HYDRO_TEMPLATE_UNIT);
  ASSERT_FALSE(tmpl.empty()) << "no " << HYDRO_TEMPLATE_UNIT;
  EXPECT_EQ(values(tmpl, "ExecStart"), std::vector<std::string>{"/usr/sbin/hydrod --instance %i"});
  EXPECT_EQ(values(tmpl, "ExecReload"),
            std::vector<std::string>{"/usr/bin/hydroctl --instance %i reload"});
  // systemd's directories of instance "east" are the ones hydrod --instance
  // east uses, and the parent of the socket hydroctl -i east connects to.
  const auto expand = [](std::string v) { return v.replace(v.find("%i"), 2, "east"); };
  ASSERT_EQ(values(tmpl, "StateDirectory").size(), 1u);
  EXPECT_EQ("/var/lib/" + expand(values(tmpl, "StateDirectory")[0]), instance::state_dir("east"));
  ASSERT_EQ(values(tmpl, "RuntimeDirectory").size(), 1u);
  EXPECT_EQ(fs::path("/run/" + expand(values(tmpl, "RuntimeDirectory")[0])),
            fs::path(instance::socket_path("east")).parent_path());
  EXPECT_EQ("/etc/" + values(tmpl, "ConfigurationDirectory").at(0) + "/east.json",
            instance::config_file("east"));
  // hydrod.service stopping must not take the instances' sockets with
  // /run/hydroctl, nor an instance stopping the plain one's.
  const std::string plain = read_unit(HYDRO_PLAIN_UNIT);
  for (const auto* unit : {&plain, &tmpl}) {
    EXPECT_EQ(values(*unit, "RuntimeDirectoryPreserve"), std::vector<std::string>{"yes"});
  }
  EXPECT_EQ(values(plain, "RuntimeDirectory"), std::vector<std::string>{"hydroctl"});
  EXPECT_EQ(fs::path(kDefaultSocket).parent_path(), fs::path(std::string(instance::kRuntimeDir)));
}

}  // namespace
}  // namespace hydro::cli::test
