#pragma once
// Small helpers for the tests that drive the tilerast program from a shell or inside tmux.
#include <sys/stat.h>

#include <chrono>
#include <cstdio>
#include <fstream>
#include <functional>
#include <sstream>
#include <string>
#include <thread>

namespace tr::test {

// The environment the tests run the demo in, whatever the machine's: NO_COLOR unset (the demo
// refuses to run without colour) and a UTF-8 locale (without one it draws spaces, and warns).
inline const std::string kDemoEnv = "env -u NO_COLOR LC_ALL=C.UTF-8";

inline std::string read_text(const std::string& path) {
  std::ifstream f(path, std::ios::binary);
  std::stringstream ss;
  ss << f.rdbuf();
  return ss.str();
}

inline bool exists(const std::string& path) {
  struct stat st {};
  return ::stat(path.c_str(), &st) == 0;
}

inline std::string trim(std::string s) {
  while (!s.empty() && (s.back() == '\n' || s.back() == ' ')) s.pop_back();
  return s;
}

// Runs a shell command and returns its standard output (and, if asked, its wait status).
inline std::string run_output(const std::string& cmd, int* status = nullptr) {
  std::string out;
  FILE* p = ::popen(cmd.c_str(), "r");
  if (!p) return out;
  char buf[4096];
  std::size_t n;
  while ((n = std::fread(buf, 1, sizeof buf, p)) > 0) out.append(buf, n);
  const int st = ::pclose(p);
  if (status) *status = st;
  return out;
}

// Polls ready() every 50 ms until it holds or timeout_ms passes; a hang fails instead of blocking.
inline bool wait_until(const std::function<bool()>& ready, int timeout_ms) {
  const auto end = std::chrono::steady_clock::now() + std::chrono::milliseconds(timeout_ms);
  while (std::chrono::steady_clock::now() < end) {
    if (ready()) return true;
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
  }
  return ready();
}

}  // namespace tr::test
