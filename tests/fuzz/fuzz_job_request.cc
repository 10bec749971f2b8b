// Fuzz target: a request body through the job service's submission path, without HTTP.
//
// bytes -> rcnav::parse_json(text, "body") (as Service::Impl::body_json: it also refuses
// nesting deeper than 64 levels) -> for an object,
// server::prepare_job(body, Limits{}, store) against a store in a temporary data directory that
// holds a dataset and a model row (so train / evaluate / dream requests get past the id lookup).
// Every JSON the service would send or store is serialised both ways (fuzz_common.h): the error
// document of an rcnav::Error, and for an accepted request its canonical request and estimate.
// Invariant of an accepted request: the canonical JSON parses again to the same canonical JSON
// (a stored job is recovered that way after a restart).
#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <memory>
#include <string>
#include <string_view>

#include <unistd.h>

#include "../server/store_rows.h"
#include "fuzz_common.h"
#include "rcnav/core/error.h"
#include "rcnav/core/json_read.h"
#include "rcnav/esn/readout.h"
#include "rcnav/esn/reservoir.h"
#include "rcnav/server/job_kinds.h"
#include "rcnav/server/options.h"
#include "rcnav/server/store.h"

namespace {

using rcnav::Json;
namespace fs = std::filesystem;
namespace srv = rcnav::server;

// A data directory for the whole process, removed at exit.
struct FuzzStore {
  fs::path dir;
  std::unique_ptr<srv::Store> store;
  FuzzStore() {
    dir = fs::temp_directory_path() / ("rcnav_fuzz_store_" + std::to_string(::getpid()));
    fs::remove_all(dir);
    fs::create_directories(dir);
    store = std::make_unique<srv::Store>(dir.string());
    // the rows that tests/server/job_kinds_test.cc uses (parsing reads their metadata only)
    srv::testing::insert_job_rows(*store);
  }
  ~FuzzStore() {
    store.reset();
    std::error_code ec;
    fs::remove_all(dir, ec);
  }
};

FuzzStore& fuzz_store() {
  static FuzzStore s;
  return s;
}

void send_error(const rcnav::Error& e) {
  Json doc = {{"error", {{"code", rcnav::error_code_name(e.code())}, {"message", e.message()}, {"field", e.field()}}}};
  rcnav::fuzz::dump_both(doc, "error document");
}

void submit(const Json& body) {
  static const srv::Limits limits;
  srv::Store& store = *fuzz_store().store;
  srv::PreparedJob job;
  try {
    job = srv::prepare_job(body, limits, store);
  } catch (const rcnav::Error& e) {
    send_error(e);
    return;
  }
  if (!job.request) rcnav::fuzz::finding("prepare_job returned no request");
  Json canonical = job.request->to_json();
  rcnav::fuzz::dump_both(canonical, "canonical request");
  rcnav::fuzz::dump_both(job.estimate.to_json(), "estimate");
  // recovery after a restart: the stored canonical request is parsed again
  try {
    srv::JobContext ctx{limits, store};
    Json again = srv::parse_job(canonical, ctx)->to_json();
    if (again != canonical)
      rcnav::fuzz::finding("canonical request changes when parsed again: " + rcnav::dump_json(canonical) + " -> " +
                           rcnav::dump_json(again));
  } catch (const rcnav::Error& e) {
    rcnav::fuzz::finding(std::string("canonical request of an accepted job is refused: ") + e.what() + ": " +
                         rcnav::dump_json(canonical));
  }
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  std::string_view text(reinterpret_cast<const char*>(data), size);
  if (text.empty()) return 0;  // the service answers 400 without parsing
  try {
    std::optional<Json> body = rcnav::fuzz::parse(text, "body", send_error);
    if (!body || !body->is_object()) return 0;  // 400 "expected a JSON object"
    submit(*body);
  } catch (const std::exception& e) {
    rcnav::fuzz::finding(std::string("uncaught exception: ") + e.what());
  }
  return 0;
}
