// Fuzz target: the config readers, each behind rcnav::parse_json as the command line and the
// server read a config:
//   exp::Experiment::parse           (an experiment config, experiments/*.json)
//   esn::ReservoirParams::from_json  (the whole input, and its "reservoir" member when present)
//   esn::ReadoutOptions::from_json   (the whole input, and its "readout" member when present)
//   sim::parse_environment           (an environment, simulator/environments/*.json)
// rcnav::Error is the expected outcome of a bad input; its message is serialised both ways
// (fuzz_common.h). Invariants of an accepted config: to_json() serialises, and parsing the
// canonical JSON gives an equal value (Experiment, ReservoirParams, ReadoutOptions); the
// experiment's cost estimate is computed too (it runs on every submitted experiment job).
#include <cstddef>
#include <cstdint>
#include <string>
#include <string_view>

#include "fuzz_common.h"
#include "rcnav/core/error.h"
#include "rcnav/core/json_read.h"
#include "rcnav/esn/reservoir.h"
#include "rcnav/esn/trainer.h"
#include "rcnav/exp/experiment.h"
#include "rcnav/sim/environment.h"

namespace {

using rcnav::Json;

std::string show(const Json& j) { return j.dump(-1, ' ', false, Json::error_handler_t::replace); }

void on_error(const rcnav::Error& e) {
  Json doc = {{"error", {{"code", rcnav::error_code_name(e.code())}, {"message", e.message()}, {"field", e.field()}}}};
  rcnav::fuzz::dump_both(doc, "error document");
}

// Runs one reader: an rcnav::Error is an answer, anything else escapes to the caller.
template <class F>
void attempt(F&& f) {
  try {
    f();
  } catch (const rcnav::Error& e) {
    on_error(e);
  }
}

template <class T>
void round_trip(const Json& j, const std::string& prefix, const char* what) {
  attempt([&] {
    T v = T::from_json(j, prefix);
    Json canonical = v.to_json();
    rcnav::fuzz::dump_both(canonical, what);
    try {
      T again = T::from_json(canonical, prefix);
      if (!(again == v)) rcnav::fuzz::finding(std::string(what) + ": parse(to_json()) differs: " + show(canonical));
    } catch (const rcnav::Error& e) {
      rcnav::fuzz::finding(std::string(what) + ": canonical JSON refused: " + e.what() + ": " + show(canonical));
    }
  });
}

void experiment(const Json& j) {
  attempt([&] {
    rcnav::exp::Experiment e = rcnav::exp::Experiment::parse(j);
    Json canonical = e.to_json();
    rcnav::fuzz::dump_both(canonical, "experiment");
    rcnav::fuzz::dump_both(e.cost().to_json(), "experiment cost");
    try {
      rcnav::exp::Experiment again = rcnav::exp::Experiment::parse(canonical);
      if (!(again == e)) rcnav::fuzz::finding("experiment: parse(to_json()) differs: " + show(canonical));
    } catch (const rcnav::Error& err) {
      rcnav::fuzz::finding(std::string("experiment: canonical JSON refused: ") + err.what() + ": " + show(canonical));
    }
  });
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  std::string_view text(reinterpret_cast<const char*>(data), size);
  try {
    std::optional<Json> parsed = rcnav::fuzz::parse(text, "config", on_error);
    if (!parsed) return 0;
    const Json& j = *parsed;
    experiment(j);
    round_trip<rcnav::esn::ReservoirParams>(j, "reservoir", "reservoir");
    round_trip<rcnav::esn::ReadoutOptions>(j, "readout", "readout");
    if (j.is_object()) {
      if (auto it = j.find("reservoir"); it != j.end())
        round_trip<rcnav::esn::ReservoirParams>(*it, "reservoir", "reservoir member");
      if (auto it = j.find("readout"); it != j.end())
        round_trip<rcnav::esn::ReadoutOptions>(*it, "readout", "readout member");
    }
    attempt([&] { (void)rcnav::sim::parse_environment(j, "fuzz"); });
  } catch (const std::exception& e) {
    rcnav::fuzz::finding(std::string("uncaught exception: ") + e.what());
  }
  return 0;
}
