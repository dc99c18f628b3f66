#pragma once
// Shared by the Asio-level link tests.
#include <utility>  // Boost 1.74 Asio in C++20 needs it first
#include <boost/asio/io_context.hpp>

#include <chrono>
#include <filesystem>
#include <stdexcept>
#include <string>

#include <stdlib.h>

namespace hydro::link::test {

// Runs the loop until `done` holds. The limit only keeps a broken build from
// hanging; nothing here asserts on speed.
template <class Pred>
bool run_until(boost::asio::io_context& io, Pred done,
               std::chrono::seconds limit = std::chrono::seconds(30)) {
  const auto end = std::chrono::steady_clock::now() + limit;
  while (!done()) {
    if (std::chrono::steady_clock::now() > end) return false;
    io.restart();
    io.run_for(std::chrono::milliseconds(5));
  }
  return true;
}

// Atomically points `link` at `target`, as udev re-creates a by-id link.
inline void point_symlink(const std::filesystem::path& link, const std::string& target) {
  const std::filesystem::path tmp = link.string() + ".new";
  std::filesystem::remove(tmp);
  std::filesystem::create_symlink(target, tmp);
  std::filesystem::rename(tmp, link);
}

// A fresh private directory under /tmp.
inline std::filesystem::path make_temp_dir(const char* prefix) {
  std::string tmpl = std::string("/tmp/") + prefix + "-XXXXXX";
  if (::mkdtemp(tmpl.data()) == nullptr) throw std::runtime_error("mkdtemp failed");
  return tmpl;
}

}  // namespace hydro::link::test
