// Peak resident memory of a piece of work, measured in a forked child (for the tests of the
// cost estimates, core/cost.h).
#pragma once

#include <sys/wait.h>
#include <unistd.h>

#include <fstream>
#include <functional>
#include <string>

namespace rcnav::testing_rss {

// kB of a /proc/self/status line ("VmHWM:  1234 kB"), -1 when absent
inline double status_kb(const char* key) {
  std::ifstream f("/proc/self/status");
  std::string line;
  while (std::getline(f, line))
    if (line.rfind(key, 0) == 0) return std::stod(line.substr(std::string(key).size() + 1));
  return -1;
}

// Runs `work` in a forked child and returns the growth of its peak resident set over its
// resident set at the start (bytes; the high-water mark is reset to the current RSS first), or
// -1 when the child failed. The caller must not have threads running (fork copies only itself).
inline double child_peak_growth(const std::function<void()>& work) {
  int fd[2];
  if (pipe(fd) != 0) return -1;
  const pid_t pid = fork();
  if (pid == 0) {
    close(fd[0]);
    { std::ofstream("/proc/self/clear_refs") << "5"; }  // VmHWM := VmRSS
    const double base = status_kb("VmRSS");
    work();
    const double growth = (status_kb("VmHWM") - base) * 1024.0;
    if (write(fd[1], &growth, sizeof growth) != sizeof growth) _exit(2);
    _exit(0);
  }
  close(fd[1]);
  double growth = -1;
  if (read(fd[0], &growth, sizeof growth) != sizeof growth) growth = -1;
  close(fd[0]);
  int status = 0;
  waitpid(pid, &status, 0);
  return WIFEXITED(status) && WEXITSTATUS(status) == 0 ? growth : -1;
}

}  // namespace rcnav::testing_rss
