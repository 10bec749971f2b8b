// tests/server/store_rows.h — the store rows that the job-kind tests (job_kinds_test.cc) and the
// request fuzzer (tests/fuzz/fuzz_job_request.cc) parse requests against. Parsing reads the
// artifacts' metadata only, so the rows need no files:
//   datasets  ds_e1 (5000 steps in e1), ds_other (5000 steps in tmaze)
//   models    mdl_1 (N = 50, 34 inputs, 2 outputs, no output feedback: the train job's default)
//             mdl_fb (the same with output feedback: it can dream)
#pragma once

#include <string>

#include "rcnav/core/json_read.h"
#include "rcnav/esn/readout.h"
#include "rcnav/esn/reservoir.h"
#include "rcnav/server/store.h"

namespace rcnav::server::testing {

inline void insert_job_rows(Store& store) {
  store.insert_artifact("datasets", {"ds_e1", "job_1", 1, {{"steps", 5000}, {"environment", "e1"}}});
  store.insert_artifact("datasets", {"ds_other", "job_2", 2, {{"steps", 5000}, {"environment", "tmaze"}}});
  esn::ReservoirParams p;
  p.size = 50;
  p.inputs = 34;
  p.outputs = 2;
  Json in_cols = Json::array();
  for (const char* g : {"distance", "colour"})
    for (int j = 0; j < 17; ++j) in_cols.push_back(std::string(g) + "_" + std::to_string(j));
  auto model_meta = [&](const esn::ReservoirParams& rp) {
    return Json{{"dataset", "ds_e1"},
                {"environment", "e1"},
                {"inputs", {"distance", "colour"}},
                {"outputs", {"x_norm", "y_norm"}},
                {"input_columns", in_cols},
                {"output_columns", {"x_norm", "y_norm"}},
                {"pose", {{"x_min", 0}, {"x_max", 10}, {"y_min", 0}, {"y_max", 5}}},
                {"reservoir", rp.to_json()},
                {"features", esn::FeatureSpec{}.to_json()}};
  };
  store.insert_artifact("models", {"mdl_1", "job_3", 3, model_meta(p)});
  esn::ReservoirParams fb = p;
  fb.feedback = true;
  store.insert_artifact("models", {"mdl_fb", "job_4", 4, model_meta(fb)});
}

}  // namespace rcnav::server::testing
