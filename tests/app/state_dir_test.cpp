// Issue 20, item 10: a read-only state dir still said "hydrod ready" and
// reset the Mega, then exited 1 at the first write. main() now asks
// state_dir_problem first; this is what it answers.
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include <gtest/gtest.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <string>

#include "hydro/app/service.hpp"

namespace hydro::app {
namespace {

namespace fs = std::filesystem;

// Runs `check` as a user that owns nothing here (root writes anywhere).
// Returns its exit code.
template <class F>
int as_nobody(F check) {
  const pid_t pid = ::fork();
  if (pid == 0) {
    if (::getuid() == 0 && (::setgid(65534) != 0 || ::setuid(65534) != 0)) ::_exit(99);
    ::_exit(check());
  }
  int status = 0;
  ::waitpid(pid, &status, 0);
  return WIFEXITED(status) ? WEXITSTATUS(status) : 98;
}

TEST(StateDir, AReadOnlyStateDirIsRefusedBeforeStart) {
  const fs::path dir = fs::temp_directory_path() / ("hydro-state-ro-" + std::to_string(::getpid()));
  fs::remove_all(dir);
  fs::create_directories(dir / "ro");
  fs::create_directories(dir / "rw");
  ::chmod(dir.c_str(), 0755);
  ::chmod((dir / "ro").c_str(), 0555);
  ::chmod((dir / "rw").c_str(), 0777);
  { std::ofstream(dir / "rw" / "history.sqlite") << ""; }
  ::chmod((dir / "rw" / "history.sqlite").c_str(), 0444);
  { std::ofstream(dir / "rw" / "ok.sqlite") << ""; }
  ::chmod((dir / "rw" / "ok.sqlite").c_str(), 0666);
  const auto ro = (dir / "ro").string(), rw = (dir / "rw").string();
  // 0: the expected answer; 1: not.
  EXPECT_EQ(as_nobody([&] {
              const auto err = state_dir_problem(ro, ro + "/history.sqlite");
              return err && err->find("state_dir " + ro + " is not writable") != std::string::npos
                         ? 0
                         : 1;
            }),
            0);
  EXPECT_EQ(as_nobody([&] {
              const auto err = state_dir_problem(rw, rw + "/history.sqlite");
              return err && err->find("history database " + rw +
                                      "/history.sqlite is not writable") != std::string::npos
                         ? 0
                         : 1;
            }),
            0);
  EXPECT_EQ(as_nobody([&] { return state_dir_problem(rw, rw + "/ok.sqlite") ? 1 : 0; }), 0);
  EXPECT_EQ(as_nobody([&] { return state_dir_problem(rw + "/new", rw + "/new/h.sqlite") ? 1 : 0; }),
            0);
  fs::remove_all(dir);
}

}  // namespace
}  // namespace hydro::app
