#include "hydro/config/serial.hpp"

#include <gtest/gtest.h>

#include <ostream>

namespace hydro::link {
namespace {

using nlohmann::json;

TEST(LinkConfig, DefaultsWithAPort) {
  json j = json::parse(R"({"port": "/dev/serial/by-id/usb-Arduino_Mega"})");
  hydro::config::Issues issues;
  auto c = parse_link_config(hydro::config::ObjectReader(&j, "serial", issues), issues);
  ASSERT_TRUE(issues.ok()) << issues.str();
  EXPECT_EQ(c.port.path, "/dev/serial/by-id/usb-Arduino_Mega");
  EXPECT_FALSE(c.port.usb.has_value());
  EXPECT_EQ(c.baud, 115200);
  EXPECT_EQ(c.session.reply_timeout.count(), 250);
  EXPECT_EQ(c.session.retries, 3);
  EXPECT_EQ(c.session.heartbeat.count(), 1000);
  EXPECT_EQ(c.session.open_timeout.count(), 3000);
  EXPECT_EQ(c.session.backoff_min.count(), 500);
  EXPECT_EQ(c.session.backoff_max.count(), 10000);
}

TEST(LinkConfig, UsbSelector) {
  json j = json::parse(R"({"usb": {"vid": "2341", "pid": "0042", "serial": "8573"}, "heartbeat_ms": 800})");
  hydro::config::Issues issues;
  auto c = parse_link_config(hydro::config::ObjectReader(&j, "serial", issues), issues);
  ASSERT_TRUE(issues.ok()) << issues.str();
  ASSERT_TRUE(c.port.usb.has_value());
  EXPECT_EQ(c.port.usb->vid, 0x2341);
  EXPECT_EQ(c.port.usb->pid, 0x0042);
  EXPECT_EQ(c.port.usb->serial, "8573");
  EXPECT_EQ(c.port.describe(), "usb vid=2341 pid=0042 serial=8573");
  EXPECT_EQ(c.session.heartbeat.count(), 800);
}

struct BadCase {
  const char* name;
  const char* json;  // nullptr: section absent
  const char* error;
};
// ctest lists a case by this, not as a dump of its bytes.
void PrintTo(const BadCase& c, std::ostream* os) { *os << c.name; }

class BadLinkConfig : public ::testing::TestWithParam<BadCase> {};

TEST_P(BadLinkConfig, NamesThePath) {
  const auto& c = GetParam();
  json j = c.json != nullptr ? json::parse(c.json) : json();
  hydro::config::Issues issues;
  parse_link_config(hydro::config::ObjectReader(c.json != nullptr ? &j : nullptr, "serial", issues),
                    issues);
  ASSERT_FALSE(issues.ok());
  EXPECT_EQ(issues.errors()[0].str(), c.error);
}

INSTANTIATE_TEST_SUITE_P(
    Cases, BadLinkConfig,
    ::testing::Values(
        BadCase{"absent", nullptr, "serial.port: required (a device path), or give usb {vid, pid, serial}"},
        BadCase{"both", R"({"port": "/dev/ttyACM0", "usb": {"vid": "2341"}})", "serial.usb: give either port or usb, not both"},
        BadCase{"empty_port", R"({"port": ""})", "serial.port: must not be empty"},
        BadCase{"vid_not_hex", R"({"usb": {"vid": "23G1"}})", "serial.usb.vid: must be 4 hex digits as lsusb shows them (e.g. \"2341\"), got \"23G1\""},
        BadCase{"vid_short", R"({"usb": {"vid": "41"}})", "serial.usb.vid: must be 4 hex digits as lsusb shows them (e.g. \"2341\"), got \"41\""},
        BadCase{"usb_empty", R"({"usb": {}})", "serial.usb: give at least one of vid, pid, serial"},
        BadCase{"usb_unknown", R"({"usb": {"product": "Mega"}})", "serial.usb: give at least one of vid, pid, serial"},
        BadCase{"heartbeat", R"({"port": "/dev/ttyACM0", "heartbeat_ms": 60000})", "serial.heartbeat_ms: must be within [100, 10000], got 60000"},
        // Passed config check, then the link never came up ("too slow").
        BadCase{"heartbeat_vs_host_timeout", R"({"port": "/dev/ttyACM0", "heartbeat_ms": 2500})", "serial.heartbeat_ms: must be under half the firmware's host timeout of 5000 ms, got 2500"},
        BadCase{"backoff", R"({"port": "/dev/ttyACM0", "backoff_min_ms": 5000, "backoff_max_ms": 1000})", "serial.backoff_max_ms: must not be below backoff_min_ms"},
        BadCase{"unknown", R"({"port": "/dev/ttyACM0", "baudrate": 9600})", "serial.baudrate: unknown key"}),
    [](const auto& p) { return std::string(p.param.name); });

}  // namespace
}  // namespace hydro::link
