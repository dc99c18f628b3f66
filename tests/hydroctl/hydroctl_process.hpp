#pragma once
// The hydroctl binary as a process of its own (HYDRO_HYDROCTL), stdout and
// stderr together, for the end-to-end tests beside a real hydrod.
#include <sys/wait.h>

#include <cstdio>
#include <string>

namespace hydro::ctltest {

struct Ran {
  int code = -1;
  std::string out;
};

// `env` is prefixed to the command line, e.g. "TZ=UTC".
inline Ran hydroctl(const std::string& args, const std::string& env = "") {
  const std::string cmd = env + (env.empty() ? "" : " ") + HYDRO_HYDROCTL " " + args + " 2>&1";
  Ran r;
  FILE* p = ::popen(cmd.c_str(), "r");
  if (p == nullptr) return r;
  char buf[4096];
  for (std::size_t n; (n = std::fread(buf, 1, sizeof buf, p)) > 0;) r.out.append(buf, n);
  const int status = ::pclose(p);
  r.code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  return r;
}

}  // namespace hydro::ctltest
