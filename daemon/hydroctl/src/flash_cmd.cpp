#include "flash_cmd.hpp"

#include <sys/wait.h>
#include <unistd.h>

#include <cerrno>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <ostream>
#include <sstream>

#include "instance.hpp"

#ifndef HYDRO_FIRMWARE_DIR
#error "HYDRO_FIRMWARE_DIR: where the hydroctl-firmware package installs the .hex files"
#endif

namespace hydro::cli {

namespace {

// The program's path on $PATH, empty when there is none.
std::string find_on_path(const std::string& program) {
  const char* path = std::getenv("PATH");
  std::istringstream dirs(path != nullptr ? path : "");
  for (std::string dir; std::getline(dirs, dir, ':');) {
    const std::string candidate = (dir.empty() ? "." : dir) + "/" + program;
    if (::access(candidate.c_str(), X_OK) == 0) return candidate;
  }
  return {};
}

// Runs argv (argv[0] at `program`), in this terminal; its exit status.
int run_program(const std::string& program, const std::vector<std::string>& argv) {
  std::vector<char*> args;
  for (const auto& s : argv) args.push_back(const_cast<char*>(s.c_str()));
  args.push_back(nullptr);
  const pid_t child = ::fork();
  if (child < 0) throw std::runtime_error(std::string("fork: ") + std::strerror(errno));
  if (child == 0) {
    ::execv(program.c_str(), args.data());
    _exit(127);
  }
  int status = 0;
  while (::waitpid(child, &status, 0) < 0) {
    if (errno != EINTR) throw std::runtime_error(std::string("waitpid: ") + std::strerror(errno));
  }
  return WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
}

std::string shell_words(const std::vector<std::string>& argv) {
  std::string line;
  for (const auto& w : argv) {
    const bool plain = w.find_first_of(" \t'\"\\$`") == std::string::npos && !w.empty();
    std::string quoted = "'";
    for (const char c : w) quoted += c == '\'' ? std::string("'\\''") : std::string(1, c);
    line += (line.empty() ? "" : " ") + (plain ? w : quoted + "'");
  }
  return line;
}

}  // namespace

std::vector<std::string> avrdude_command(const std::string& port, const std::string& hex) {
  return {"avrdude", "-p", "atmega2560", "-c", "wiring", "-P",
          port,      "-b", "115200",     "-D", "-U",     "flash:w:" + hex + ":i"};
}

int cmd_flash(const Args& args, Context& ctx) {
  std::string port = "/dev/ttyACM0";
  bool active_low = false, dry_run = false;
  std::optional<std::string> hex_arg;
  auto cli = command_parser(
      "flash [--port PORT] [--active-low | --hex FILE] [--dry-run]",
      "Writes the hydro-bridge firmware to an Arduino Mega 2560 with avrdude, through\n"
      "its stock bootloader over USB. Stop the hydrod that uses the port first\n"
      "(sudo systemctl stop hydrod, or hydrod@NAME): it holds the port.");
  cli.value("--port", "PORT", "the Mega's serial port (default /dev/ttyACM0; see hydroctl ports)",
            port);
  cli.flag("--active-low", "hydro-bridge-low.hex, for relay boards that switch on at LOW",
           active_low);
  cli.value("--hex", "FILE",
            "another image (e.g. a build's firmware-bridge/firmware/hydro-bridge.hex)", hex_arg);
  cli.flag("--dry-run", "print the avrdude command instead of running it", dry_run);
  cli.epilog("The images come with the hydroctl-firmware package (" HYDRO_FIRMWARE_DIR ").");
  if (!parse_args(cli, args, ctx)) return kOk;
  if (port.empty()) throw UsageError("--port needs a path");
  if (active_low && hex_arg) throw UsageError("give --active-low or --hex, not both");
  const std::string hex = hex_arg
                              ? *hex_arg
                              : std::string(HYDRO_FIRMWARE_DIR) +
                                    (active_low ? "/hydro-bridge-low.hex" : "/hydro-bridge.hex");
  // avrdude's -U is memory:op:file:format; a ':' in the file would split it.
  if (hex.find(':') != std::string::npos) throw UsageError("the image path must not contain ':'");
  std::error_code ec;
  if (!std::filesystem::is_regular_file(hex, ec)) {
    ctx.err << "hydroctl: flash: " << hex << " not found"
            << (hex_arg ? ""
                        : " (is hydroctl-firmware installed? sudo apt install hydroctl-firmware)")
            << '\n';
    return kFailed;
  }
  const auto argv = avrdude_command(port, hex);
  if (dry_run) {
    ctx.out << shell_words(argv) << '\n';
    return kOk;
  }
  if (!std::filesystem::exists(port, ec)) {
    ctx.err << "hydroctl: flash: " << port
            << " does not exist (hydroctl ports lists the serial ports)\n";
    return kFailed;
  }
  link::PortInfo device;  // as `ports` would list it: the device, reached by the path given
  device.path = std::filesystem::canonical(port, ec).string();
  device.by_id = port;
  for (const auto& unit : users_of(device, configured_daemons(ctx.config_dir)))
    ctx.err << "hydroctl: flash: " << unit << "'s config names " << port
            << "; if it runs, stop it first (sudo systemctl stop " << unit << ")\n";
  const std::string avrdude = find_on_path("avrdude");
  if (avrdude.empty()) {
    ctx.err << "hydroctl: flash: avrdude not found on PATH (sudo apt install avrdude)\n";
    return kFailed;
  }
  ctx.out << shell_words(argv) << '\n' << std::flush;
  const int status = run_program(avrdude, argv);
  if (status != 0) {
    ctx.err << "hydroctl: flash: avrdude failed (exit " << status << ")\n";
    return kFailed;
  }
  ctx.out << "flashed " << hex << " to " << port << '\n';
  return kOk;
}

}  // namespace hydro::cli
