#include "progress.h"

#include <unistd.h>

#include <cstdio>

namespace rcnav::cli {

ProgressLine::ProgressLine(bool enabled) : enabled_(enabled), tty_(isatty(STDERR_FILENO) != 0) {}
ProgressLine::~ProgressLine() { finish(); }

void ProgressLine::update(std::string_view stage, double fraction) {
  if (!enabled_) return;
  int pct = static_cast<int>(fraction * 100.0 + 0.5);
  if (pct < 0) pct = 0;
  if (pct > 100) pct = 100;
  if (tty_) {
    if (pct == last_percent_ && stage == last_stage_) return;
    std::fprintf(stderr, "\r\033[K[%3d%%] %.*s", pct, static_cast<int>(stage.size()), stage.data());
    std::fflush(stderr);
    dirty_ = true;
  } else if (stage != last_stage_) {
    std::fprintf(stderr, "[%3d%%] %.*s\n", pct, static_cast<int>(stage.size()), stage.data());
  }
  last_percent_ = pct;
  last_stage_ = std::string(stage);
}

void ProgressLine::finish() {
  if (dirty_ && tty_) std::fprintf(stderr, "\r\033[K");
  dirty_ = false;
}

}  // namespace rcnav::cli
