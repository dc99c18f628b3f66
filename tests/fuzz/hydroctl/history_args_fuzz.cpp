// `hydroctl history ARGS...` (daemon/hydroctl history_cmd): every option and
// time form on the command line. One argument per input line. The socket
// path leads nowhere, so a valid command line ends "unreachable" (exit 3)
// and an invalid one is a usage error (exit 2) with a message; nothing else
// (no crash, no other exception, no "failed").
#include <sstream>
#include <string>
#include <vector>

#include "fuzz_input.hpp"
#include "hydro/cli/cli.hpp"

namespace cli = hydro::cli;

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  std::vector<std::string> args = {"history"};
  hydro::fuzz::for_each_line(hydro::fuzz::as_text(data, size),
                             [&](std::string_view a) { args.emplace_back(a); });
  for (const auto& a : args) {
    // Never let an input point hydroctl at a real daemon's socket, or at a
    // real file to read as a history (--db; history_db_test covers it).
    if (a.find("--socket") != std::string::npos || a.find("--db") != std::string::npos) return 0;
    // A NUL ends a real argv string early.
    if (a.find('\0') != std::string::npos) return 0;
  }
  std::istringstream in;
  std::ostringstream out, err;
  cli::Context ctx(in, out, err);
  ctx.socket_path = "/nonexistent/hydro-fuzz/hydrod.sock";
  ctx.runtime_dir = "/nonexistent/hydro-fuzz";  // -i NAME: no real instance either
  ctx.now_ms = [] { return std::int64_t{1'714'557'600'000}; };
  ctx.sleep = [](std::chrono::milliseconds) {};
  const int rc = cli::run(args, ctx);
  const bool help = out.str().rfind("usage: hydroctl history", 0) == 0;
  HYDRO_FUZZ_CHECK(rc == cli::kUsage || rc == cli::kUnreachable || (rc == cli::kOk && help),
                   "exit %d: %s", rc, err.str().c_str());
  if (rc == cli::kUsage) HYDRO_FUZZ_CHECK(!err.str().empty(), "usage error without a message");
  return 0;
}
