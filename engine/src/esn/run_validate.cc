// engine/src/esn/run_validate.cc — validation of run requests (run_validate.h).
#include "run_validate.h"

#include <string>

#include "rcnav/core/error.h"

namespace rcnav::esn {
namespace {

std::string run_field(std::size_t k, std::size_t b, const char* name) {
  return index_field(index_field("runs", k), b) + "." + name;
}

void validate_run(const Reservoir& res, const RunSpec& r, const RunOptions& opt, std::size_t k,
                  std::size_t b) {
  const ReservoirParams& p = res.params;
  auto f = [&](const char* name) { return run_field(k, b, name); };
  if (r.seq.length < 2) throw Error(f("seq.length"), "a sequence needs at least 2 samples");
  if (r.t_end < -1) throw Error(f("t_end"), "must be -1 (whole sequence) or a step");
  const int t_end = resolved_end(r);
  if (r.t_begin < 0 || r.t_begin >= t_end)
    throw Error(f("t_begin"), "must satisfy 0 <= t_begin < t_end");
  if (t_end > r.seq.length - 1)
    throw Error(f("t_end"), "must be <= length - 1 (step t predicts y(t+1))");
  if (r.washout < 0) throw Error(f("washout"), "must be >= 0");
  if (r.washout_state != nullptr && (r.washout < 1 || r.washout > t_end - r.t_begin))
    throw Error(f("washout_state"), "needs 1 <= washout <= steps of the run");
  if (p.inputs > 0 && !r.seq.has_u()) throw Error(f("seq.u"), "the reservoir has inputs but u is null");
  const bool emits = opt.sink && r.emit_features;
  bool needs_y = r.mode != RunMode::kFree || emits || r.y0 == nullptr;
  if (needs_y && !r.seq.has_y())
    throw Error(f("seq.y"), "desired outputs are required (teacher forcing, features or y0 == null)");
  if ((r.seq.u != nullptr && r.seq.u_f32 != nullptr) || (r.seq.y != nullptr && r.seq.y_f32 != nullptr))
    throw Error(f("seq"), "give u or u_f32, y or y_f32, not both");
  if (r.seq.y_first != nullptr && !r.seq.has_y() && r.seq.length > 1)
    throw Error(f("seq.y_first"), "y_first goes with the rows y_d(1..) in y or y_f32");
  if (r.predictions != nullptr && r.predictions_f32 != nullptr)
    throw Error(f("predictions_f32"), "give predictions or predictions_f32, not both");
  if (r.mode == RunMode::kTeacherForced && r.y0 != nullptr)
    throw Error(f("y0"), "teacher-forced runs take y(t_begin) from the data; y0 must be null");
  if (r.mode == RunMode::kMixed && r.forced == nullptr) throw Error(f("forced"), "mixed runs need a mask");
  if (r.mode != RunMode::kMixed && r.forced != nullptr) throw Error(f("forced"), "only mixed runs take a mask");
  const bool needs_readout = r.mode != RunMode::kTeacherForced || r.predictions != nullptr || r.predictions_f32 != nullptr ||
                             r.final_output != nullptr;
  if (needs_readout && r.readout == nullptr)
    throw Error(f("readout"), "free/mixed runs and predictions need a readout");
  if (r.readout != nullptr) {
    const Readout& ro = *r.readout;
    const int cols = ro.features.count(p.size, p.inputs, p.outputs);
    if (ro.w_out.rows() != p.outputs || ro.w_out.cols() != cols)
      throw Error(f("readout.w_out"), "has shape " + std::to_string(ro.w_out.rows()) + "x" +
                                          std::to_string(ro.w_out.cols()) + ", expected " +
                                          std::to_string(p.outputs) + "x" + std::to_string(cols));
    if (!ro.w_out.allFinite()) throw Error(f("readout.w_out"), "must be finite");
  }
}

}  // namespace

void validate_batch(const std::vector<ReservoirRuns>& batch, const RunOptions& opt) {
  if (opt.block_rows < 1 || opt.block_rows > 65536)
    throw Error("options.block_rows", "must be in [1, 65536]");
  for (std::size_t k = 0; k < batch.size(); ++k) {
    const Reservoir* res = batch[k].reservoir;
    if (res == nullptr) throw Error(index_field("runs", k) + ".reservoir", "is null");
    const ReservoirParams& p = res->params;
    if (res->w_res.rows() != p.size || res->w_res.cols() != p.size || res->w_in.rows() != p.size ||
        res->w_in.cols() != p.inputs || res->w_fb.rows() != p.size ||
        res->w_fb.cols() != (p.feedback ? p.outputs : 0) || res->bias.size() != p.size)
      throw Error(index_field("runs", k) + ".reservoir", "weights do not match the parameters");
    const double stacked = static_cast<double>(p.size + p.inputs + p.outputs + 1);
    if (stacked * static_cast<double>(batch[k].runs.size()) > 2e9)
      throw Error(ErrorCode::kLimit, index_field("runs", k),
                  "(size + inputs + outputs + 1) x runs must stay below 2e9 (32-bit offsets)");
    if (opt.sink && opt.features.count(p.size, p.inputs, p.outputs) < 1)
      throw Error("options.features", "no feature block is switched on");
    for (std::size_t b = 0; b < batch[k].runs.size(); ++b) validate_run(*res, batch[k].runs[b], opt, k, b);
  }
}

}  // namespace rcnav::esn
