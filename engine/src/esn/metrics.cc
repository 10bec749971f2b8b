// Error measures (metrics.h): MSE, NMSE as in the paper's eq. (5), NRMSE, r².
#include "rcnav/esn/metrics.h"

#include <cmath>
#include <limits>
#include <string>

#include "rcnav/core/error.h"

namespace rcnav::esn {

double nmse_of(double mse, double variance) {
  if (variance > 0.0) return mse / variance;
  return mse == 0.0 ? 0.0 : std::numeric_limits<double>::infinity();
}

double mean_nmse(const Eigen::VectorXd& mse, const Eigen::VectorXd& variance) {
  RCNAV_ASSERT(mse.size() == variance.size() && mse.size() > 0);
  double s = 0.0;
  for (Eigen::Index i = 0; i < mse.size(); ++i) s += nmse_of(mse(i), variance(i));
  return s / static_cast<double>(mse.size());
}

ErrorMetrics compute_errors(const Eigen::Ref<const Eigen::MatrixXd>& predicted,
                            const Eigen::Ref<const Eigen::MatrixXd>& desired, const std::string& field) {
  if (predicted.rows() != desired.rows() || predicted.cols() != desired.cols())
    throw Error(field, "shape " + std::to_string(predicted.rows()) + "x" + std::to_string(predicted.cols()) +
                           " does not match the desired outputs " + std::to_string(desired.rows()) + "x" +
                           std::to_string(desired.cols()));
  if (desired.rows() < 1 || desired.cols() < 1) throw Error(field, "no samples to evaluate");
  const Eigen::Index n = desired.rows(), m = desired.cols();
  ErrorMetrics e;
  e.samples = static_cast<long>(n);
  e.mse.resize(m);
  e.variance.resize(m);
  e.nmse.resize(m);
  for (Eigen::Index i = 0; i < m; ++i) {
    double mean = desired.col(i).mean();
    double se = 0.0, sv = 0.0;
    for (Eigen::Index t = 0; t < n; ++t) {
      double d = predicted(t, i) - desired(t, i);
      double c = desired(t, i) - mean;
      se += d * d;
      sv += c * c;
    }
    e.mse(i) = se / static_cast<double>(n);
    e.variance(i) = sv / static_cast<double>(n);
    e.nmse(i) = nmse_of(e.mse(i), e.variance(i));
  }
  e.mean_mse = e.mse.mean();
  e.nmse_mean = e.nmse.mean();
  e.nrmse = std::sqrt(e.nmse_mean);
  return e;
}

double squared_correlation(const Eigen::Ref<const Eigen::VectorXd>& a, const Eigen::Ref<const Eigen::VectorXd>& b) {
  RCNAV_ASSERT(a.size() == b.size() && a.size() > 0);
  const double ma = a.mean(), mb = b.mean();
  double sab = 0.0, saa = 0.0, sbb = 0.0;
  for (Eigen::Index t = 0; t < a.size(); ++t) {
    double da = a(t) - ma, db = b(t) - mb;
    sab += da * db;
    saa += da * da;
    sbb += db * db;
  }
  if (saa <= 0.0 || sbb <= 0.0) return 0.0;
  return (sab * sab) / (saa * sbb);
}

long divergence_row(const Eigen::Ref<const Eigen::MatrixXd>& predicted, const Eigen::Ref<const Eigen::MatrixXd>& desired,
                    double margin) {
  if (desired.rows() == 0 || desired.cols() != predicted.cols()) return -1;
  const Eigen::RowVectorXd lo = desired.colwise().minCoeff(), hi = desired.colwise().maxCoeff();
  const Eigen::RowVectorXd span = (hi - lo).cwiseMax(1e-12);
  for (Eigen::Index t = 0; t < predicted.rows(); ++t)
    for (Eigen::Index o = 0; o < predicted.cols(); ++o) {
      const double v = predicted(t, o);
      if (!(v >= lo(o) - margin * span(o) && v <= hi(o) + margin * span(o))) return static_cast<long>(t);
    }
  return -1;
}

}  // namespace rcnav::esn
