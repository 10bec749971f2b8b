// The rcnav program: `rcnav <command> [flags]`, `rcnav --help`, `rcnav <command> --help`.
#include <unistd.h>

#include <cerrno>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <exception>
#include <iostream>
#include <string>
#include <vector>

#include "command.h"
#include "launched_farm.h"
#include "rcnav/server/local_jobs.h"
#include "rcnav/core/error.h"
#include "rcnav/core/memory.h"
#include "rcnav/sim/environment.h"

namespace rcnav::cli {

std::map<std::string, Command>& registry() {
  static std::map<std::string, Command> r;
  return r;
}

Args::Args(std::vector<std::string> argv) {
  for (std::size_t i = 0; i < argv.size(); ++i) {
    const std::string& a = argv[i];
    if (a.rfind("--", 0) == 0 && a.size() > 2) {
      auto eq = a.find('=');
      if (eq != std::string::npos) {
        values_[a.substr(2, eq - 2)] = a.substr(eq + 1);
      } else if (i + 1 < argv.size() && argv[i + 1].rfind("--", 0) != 0) {
        values_[a.substr(2)] = argv[++i];
      } else {
        values_[a.substr(2)] = "";
      }
    } else {
      positional_.push_back(a);
    }
  }
}

bool Args::has(const std::string& name) const { return values_.count(name) > 0; }

std::string Args::str(const std::string& name, const std::string& fallback) {
  used_.insert(name);
  auto it = values_.find(name);
  if (it == values_.end()) return fallback;
  if (it->second.empty()) throw Error("--" + name, "needs a value");
  return it->second;
}

long long Args::integer(const std::string& name, long long fallback) {
  std::string s = str(name, "");
  if (s.empty()) return fallback;
  try {
    std::size_t pos = 0;
    long long v = std::stoll(s, &pos);
    if (pos != s.size()) throw std::invalid_argument(s);
    return v;
  } catch (const std::exception&) {
    throw Error("--" + name, "expected an integer, got '" + s + "'");
  }
}

double Args::number(const std::string& name, double fallback) {
  std::string s = str(name, "");
  if (s.empty()) return fallback;
  try {
    std::size_t pos = 0;
    double v = std::stod(s, &pos);
    if (pos != s.size()) throw std::invalid_argument(s);
    return v;
  } catch (const std::exception&) {
    throw Error("--" + name, "expected a number, got '" + s + "'");
  }
}

bool Args::flag(const std::string& name) {
  used_.insert(name);
  auto it = values_.find(name);
  if (it == values_.end()) return false;
  if (it->second.empty() || it->second == "true" || it->second == "1") return true;
  if (it->second == "false" || it->second == "0") return false;
  // "--flag word": the word was a positional argument
  positional_.push_back(it->second);
  it->second.clear();
  return true;
}

void Args::finish() const {
  for (const auto& [k, v] : values_)
    if (!used_.count(k)) throw Error("--" + k, "unknown flag (see --help)");
}

void check_output_file(const std::string& path, const std::string& field) {
  if (path.empty()) return;
  namespace fs = std::filesystem;
  std::error_code ec;
  const fs::path p(path);
  if (fs::is_directory(p, ec)) throw Error(field, path + " is a folder; give a file name");
  const fs::path dir = p.has_parent_path() ? p.parent_path() : fs::path(".");
  if (!fs::is_directory(dir, ec)) throw Error(ErrorCode::kNotFound, field, "no folder " + dir.string() + " to write " + path + " in");
  // an existing file needs only to be writable itself (/dev/null, a file in a read-only folder);
  // a new one needs a folder it can be created in
  const bool exists = fs::exists(p, ec);
  if (exists ? ::access(p.c_str(), W_OK) != 0 : ::access(dir.c_str(), W_OK | X_OK) != 0)
    throw Error(ErrorCode::kIo, field, "cannot write " + path + ": " + std::strerror(errno));
}

static void print_help() {
  std::printf(
      "rcnav %s: reservoir computing for autonomous-robot navigation\n\n"
      "usage: rcnav <command> [flags]      rcnav <command> --help\n\ncommands:\n",
      RCNAV_VERSION);
  for (const auto& [name, c] : registry()) std::printf("  %-12s %s\n", name.c_str(), c.summary.c_str());
}

}  // namespace rcnav::cli

namespace {

// "{environments}" in a usage text -> the bundled environments, wrapped at 90 columns with the
// indentation of the placeholder's line, so that --help always lists what is installed
std::string expand_usage(std::string usage) {
  const std::string key = "{environments}";
  const auto at = usage.find(key);
  if (at == std::string::npos) return usage;
  const auto line_start = usage.rfind('\n', at) == std::string::npos ? 0 : usage.rfind('\n', at) + 1;
  const std::string indent(at - line_start, ' ');
  std::string list, line;
  for (const std::string& name : rcnav::sim::bundled_environments()) {
    if (!line.empty() && indent.size() + line.size() + 1 + name.size() > 90) {
      list += line + "\n" + indent;
      line.clear();
    }
    line += (line.empty() ? "" : " ") + name;
  }
  list += line;
  return usage.replace(at, key.size(), list);
}

}  // namespace

int main(int argc, char** argv) {
  using namespace rcnav::cli;
  rcnav::configure_allocator();  // before any thread starts (see rcnav/core/memory.h)
  std::vector<std::string> words(argv + 1, argv + argc);
  if (words.empty() || words[0] == "--help" || words[0] == "-h" || words[0] == "help") {
    print_help();
    return words.empty() ? 2 : 0;
  }
  if (words[0] == "--version") {
    std::printf("rcnav %s\n", RCNAV_VERSION);
    return 0;
  }
  auto it = registry().find(words[0]);
  if (it == registry().end()) {
    std::fprintf(stderr, "error: unknown command '%s'\n\n", words[0].c_str());
    print_help();
    return 2;
  }
  std::vector<std::string> rest(words.begin() + 1, words.end());
  for (const auto& w : rest) {
    if (w == "--help" || w == "-h") {
      std::printf("%s\n", expand_usage(it->second.usage).c_str());
      return 0;
    }
  }
  // under mpirun, an error on any rank ends every rank (none waits for one that stopped)
  auto fail = [](const char* what) {
    rcnav::Farm* f = active_farm();
    if (f && f->ranks() > 1) {
      std::fprintf(stderr, "error (rank %d of %d): %s\n", f->rank(), f->ranks(), what);
      rcnav::server::remove_rank_folder();
      f->abort(1);
    }
    std::fprintf(stderr, "error: %s\n", what);
    return 1;
  };
  try {
    Args args(rest);
    return it->second.run(args);
  } catch (const std::exception& e) {
    return fail(e.what());
  }
}
