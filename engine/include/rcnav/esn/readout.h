// rcnav/esn/readout.h — linear readouts and what they read.
//
// Feature vector of one step, in this order (see reservoir.h for the time indexing):
//
//   z(t) = [ x(t+1) (N) ; u(t) (inputs) ; y(t) (outputs) ; 1 ]
//
// each block present only when switched on in FeatureSpec. A readout is Wout of shape
// outputs x feature_count(spec); y(t+1) = Wout z(t).
#pragma once

#include <Eigen/Core>

#include "rcnav/core/json_read.h"

namespace rcnav::esn {

struct FeatureSpec {
  bool state = true;    // x(t+1)
  bool input = true;    // u(t)
  bool output = false;  // y(t) (teacher-forced value while training, own output in free run)
  bool bias = true;     // constant 1

  int count(int n, int inputs, int outputs) const {
    return (state ? n : 0) + (input ? inputs : 0) + (output ? outputs : 0) + (bias ? 1 : 0);
  }
  static FeatureSpec from_json(const Json& j, const std::string& prefix = "readout.features");
  Json to_json() const;
  bool operator==(const FeatureSpec&) const = default;
};

struct Readout {
  FeatureSpec features;
  Eigen::MatrixXd w_out;   // outputs x features
  double lambda = 0.0;     // ridge regularisation that produced w_out
  bool bias_penalised = false;  // whether the bias column was penalised by lambda
};

}  // namespace rcnav::esn
