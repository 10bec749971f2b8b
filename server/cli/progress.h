// A one-line progress display on stderr for long commands ("[ 42%] tmaze_e1: harvest").
// Redraws in place on a terminal; on a pipe or file it prints a line only when the stage changes.
#pragma once

#include <string>
#include <string_view>

namespace rcnav::cli {

class ProgressLine {
 public:
  explicit ProgressLine(bool enabled = true);
  ~ProgressLine();
  void update(std::string_view stage, double fraction);
  void finish();

 private:
  bool enabled_, tty_;
  std::string last_stage_;
  int last_percent_ = -1;
  bool dirty_ = false;
};

}  // namespace rcnav::cli
