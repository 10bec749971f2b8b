#include "rcnav/core/cost.h"

#include <algorithm>
#include <cstdio>

namespace rcnav {

namespace {
std::string largest(const std::map<std::string, double>& m) {
  std::string best;
  double v = 0.0;
  for (const auto& [k, x] : m)
    if (x > v) best = k, v = x;
  return best;
}
}  // namespace

void Cost::add_reservoir(const std::string& field, double unit_steps, double flops) {
  reservoir_unit_steps += unit_steps;
  add_work(field, flops);
}

void Cost::add_robot(const std::string& field, double steps, double flops) {
  robot_steps += steps;
  add_work(field, flops);
}

void Cost::add_ridge(const std::string& field, double solves, double flops) {
  ridge_solves += solves;
  add_work(field, flops);
}

void Cost::add_work(const std::string& field, double flops) {
  work += flops;
  work_by_field[field] += flops;
}

void Cost::add_bytes(const std::string& field, double bytes) {
  peak_bytes += bytes;
  bytes_by_field[field] += bytes;
}

void Cost::then(const Cost& s) {
  reservoir_unit_steps += s.reservoir_unit_steps;
  robot_steps += s.robot_steps;
  ridge_solves += s.ridge_solves;
  work += s.work;
  for (const auto& [k, v] : s.work_by_field) work_by_field[k] += v;
  if (s.peak_bytes > peak_bytes) {
    peak_bytes = s.peak_bytes;
    bytes_by_field = s.bytes_by_field;
  }
}

Cost& Cost::operator+=(const Cost& s) {
  reservoir_unit_steps += s.reservoir_unit_steps;
  robot_steps += s.robot_steps;
  ridge_solves += s.ridge_solves;
  work += s.work;
  peak_bytes += s.peak_bytes;
  for (const auto& [k, v] : s.work_by_field) work_by_field[k] += v;
  for (const auto& [k, v] : s.bytes_by_field) bytes_by_field[k] += v;
  return *this;
}

Cost Cost::scaled(double k) const {
  Cost c = *this;
  c.reservoir_unit_steps *= k;
  c.robot_steps *= k;
  c.ridge_solves *= k;
  c.work *= k;
  c.peak_bytes *= k;
  for (auto& [f, v] : c.work_by_field) v *= k;
  for (auto& [f, v] : c.bytes_by_field) v *= k;
  return c;
}

std::string Cost::dominant_work_field() const { return largest(work_by_field); }
std::string Cost::dominant_memory_field() const { return largest(bytes_by_field); }

Json Cost::to_json() const {
  return Json{{"reservoir_unit_steps", reservoir_unit_steps},
              {"robot_steps", robot_steps},
              {"ridge_solves", ridge_solves},
              {"work_flops", work},
              {"peak_bytes", peak_bytes},
              {"dominant_work_field", dominant_work_field()},
              {"dominant_memory_field", dominant_memory_field()}};
}

std::string format_bytes(double b) {
  const char* units[] = {"B", "kB", "MB", "GB", "TB"};
  int u = 0;
  while (b >= 1000.0 && u < 4) b /= 1000.0, ++u;
  char s[32];
  std::snprintf(s, sizeof s, u == 0 ? "%.0f %s" : "%.3g %s", b, units[u]);
  return s;
}

std::string format_flops(double f) {
  char s[32];
  std::snprintf(s, sizeof s, "%.2g flop", f);
  return s;
}

}  // namespace rcnav
