// `hydroctl flash`: the avrdude command it runs is firmware-bridge/README.md's
// recipe, and what is missing (the image, the port, avrdude) is named.
#include <cstdlib>
#include <fstream>
#include <regex>
#include <sstream>

#include <gtest/gtest.h>

#include "flash_cmd.hpp"
#include "test_server.hpp"

namespace hydro::cli::test {
namespace {

// README's command, joined onto one line, its image path replaced by IMAGE.
std::string readme_recipe() {
  std::ifstream in(std::string(HYDRO_SOURCE_DIR) + "/firmware-bridge/README.md");
  std::ostringstream text;
  text << in.rdbuf();
  std::smatch m;
  const std::string all = text.str();
  if (!std::regex_search(all, m, std::regex(R"(avrdude -p atmega2560[^\n]*\\\n[^\n]*:i)"))) return {};
  std::string line = std::regex_replace(m.str(), std::regex(R"(\s*\\\n\s*)"), " ");
  return std::regex_replace(line, std::regex(R"(flash:w:[^ ]*hydro-bridge\.hex:i)"), "flash:w:IMAGE:i");
}

std::string with_image(std::string line, const std::string& hex) {
  const auto at = line.find(hex);
  return at == std::string::npos ? line : line.replace(at, hex.size(), "IMAGE");
}

TEST(FlashCommand, DryRunPrintsTheReadmesRecipe) {
  TempDir dir;
  const std::string hex = dir.file("hydro-bridge.hex");
  std::ofstream(hex) << ":00000001FF\n";
  const std::string recipe = readme_recipe();
  ASSERT_NE(recipe, "") << "no avrdude recipe in firmware-bridge/README.md";
  struct Case {
    std::vector<std::string> args;
    std::string expected;
  };
  const std::vector<Case> cases = {
      {{"flash", "--dry-run", "--hex", hex}, recipe},
      {{"flash", "--hex=" + hex, "--dry-run", "--port", "/dev/ttyUSB1"},
       std::regex_replace(recipe, std::regex("-P /dev/ttyACM0"), "-P /dev/ttyUSB1")},
  };
  for (const auto& c : cases) {
    SCOPED_TRACE(testing::PrintToString(c.args));
    const auto r = run_cli(c.args, "/nonexistent");
    EXPECT_EQ(r.code, kOk) << r.err;
    EXPECT_EQ(with_image(r.out, hex), c.expected + "\n");
  }
  // The words avrdude gets are the ones printed (one word: the -U argument).
  const auto argv = avrdude_command("/dev/ttyACM0", hex);
  std::string joined;
  for (const auto& w : argv) joined += (joined.empty() ? "" : " ") + w;
  EXPECT_EQ(with_image(joined, hex), recipe);
}

TEST(FlashCommand, WhatIsMissingIsNamed) {
  TempDir dir;
  const std::string hex = dir.file("hydro-bridge.hex"), port = dir.file("ttyACM0");
  std::ofstream(hex) << ":00000001FF\n";
  std::ofstream(port) << "";
  std::ofstream(dir.file("hydroctl.json")) << R"({"serial": {"port": ")" + port + R"("}})";
  const std::string saved_path = std::getenv("PATH") != nullptr ? std::getenv("PATH") : "";
  ::setenv("PATH", dir.path().c_str(), 1);  // nothing called avrdude there
  struct Case {
    std::vector<std::string> args;
    int code;
    std::vector<std::string> said;
  };
  const std::vector<Case> cases = {
      // The packaged images, when hydroctl-firmware is not installed.
      {{"flash", "--dry-run"}, kFailed,
       {"/hydroctl/firmware/hydro-bridge.hex not found (is hydroctl-firmware installed?"}},
      {{"flash", "--active-low", "--dry-run"}, kFailed, {"/hydroctl/firmware/hydro-bridge-low.hex not found"}},
      {{"flash", "--hex", dir.file("none.hex")}, kFailed, {dir.file("none.hex") + " not found\n"}},
      {{"flash", "--hex", hex, "--port", dir.file("ttyNONE")}, kFailed,
       {dir.file("ttyNONE") + " does not exist (hydroctl ports lists the serial ports)"}},
      {{"flash", "--hex", hex, "--port", port}, kFailed,
       {"hydrod's config names " + port + "; if it runs, stop it first (sudo systemctl stop hydrod)",
        "avrdude not found on PATH (sudo apt install avrdude)"}},
      {{"flash", "--hex", hex, "--active-low"}, kUsage, {"give --active-low or --hex, not both"}},
      {{"flash", "--hex", "a:b.hex"}, kUsage, {"must not contain ':'"}},
      {{"flash", "now"}, kUsage, {"unexpected argument 'now'"}},
      {{"flash", "--port"}, kUsage, {"--port: missing value"}},
  };
  for (const auto& c : cases) {
    SCOPED_TRACE(testing::PrintToString(c.args));
    const auto r = run_cli(c.args, "/nonexistent", "UTC",
                           [&](Context& ctx) { ctx.config_dir = dir.path(); });
    EXPECT_EQ(r.code, c.code) << r.err;
    for (const auto& s : c.said) EXPECT_NE(r.err.find(s), std::string::npos) << r.err;
  }
  ::setenv("PATH", saved_path.c_str(), 1);
}

}  // namespace
}  // namespace hydro::cli::test
