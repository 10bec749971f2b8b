// rcnav/server/cli/command.h — subcommands of the rcnav program.
//
// Each subcommand lives in its own cmd_<name>.cc and registers itself with RCNAV_COMMAND:
//
//   static int run_demo(const rcnav::cli::Args& args) { ... return 0; }
//   RCNAV_COMMAND(demo, "train and test a reservoir on a generated task", usage_text, run_demo);
//
// Args is a small flag parser: "--name value", "--name=value" and boolean "--flag"; every flag a
// command does not read is an error (so a misspelt flag never passes silently).
#pragma once

#include <functional>
#include <map>
#include <set>
#include <string>
#include <vector>

namespace rcnav::cli {

class Args {
 public:
  Args(std::vector<std::string> argv);  // the words after the subcommand name

  // --name value; fallback when absent. Errors name the flag.
  std::string str(const std::string& name, const std::string& fallback = "");
  long long integer(const std::string& name, long long fallback);
  double number(const std::string& name, double fallback);
  bool flag(const std::string& name);       // present (or =true/=false)
  bool has(const std::string& name) const;
  // positional words (not flags)
  const std::vector<std::string>& positional() const { return positional_; }
  // throws if a flag was given that no call above asked for
  void finish() const;

 private:
  std::map<std::string, std::string> values_;
  std::set<std::string> used_;
  std::vector<std::string> positional_;
};

struct Command {
  std::string name;
  std::string summary;  // one line for `rcnav --help`
  std::string usage;    // full text for `rcnav <name> --help`
  std::function<int(Args&)> run;
};

std::map<std::string, Command>& registry();

// Checks, before any work starts, that the file `path` (given with the flag `field`) can be
// written at the end: it is not a folder, its folder exists, and it is writable if it exists, or
// its folder is if it does not. Throws an Error naming the flag otherwise. An empty path (no
// output asked for) passes.
void check_output_file(const std::string& path, const std::string& field);

struct Registrar {
  Registrar(Command c) { registry()[c.name] = std::move(c); }
};

}  // namespace rcnav::cli

#define RCNAV_COMMAND(name, summary, usage, fn) \
  static ::rcnav::cli::Registrar rcnav_registrar_##name({#name, summary, usage, fn})
