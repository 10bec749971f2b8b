// faulty_sensors_findings.cc — The paper's findings that the faulty-sensor kind (faulty_sensors.cc)
// checks: Fig. 7: Setup 4 stays nearly flat as sensors break while Setup 2 degrades
// (faulty_sensors_e5). Each check runs only when its presets are among the results;
// findings_markdown (findings.cc) puts the rows in the report.
#include "rcnav/exp/kind_reports.h"

#include <cmath>

#include "rcnav/exp/report.h"

namespace rcnav::exp {

std::vector<Finding> faulty_sensors_findings(const std::vector<Json>& results) {
  std::vector<Finding> out;
  {
    const Json* fs5 = result_named(results, "faulty_sensors_e5");
    if (fs5 != nullptr && (*fs5)["metrics"].contains("curve") && (*fs5)["metrics"]["curve"].size() >= 2) {
      const Json& c = (*fs5)["metrics"]["curve"];
      const double s2a = c.front()["setup2"]["mean"].get<double>(), s2b = c.back()["setup2"]["mean"].get<double>();
      const double s4a = c.front()["setup4"]["mean"].get<double>(), s4b = c.back()["setup4"]["mean"].get<double>();
      const int kmax = c.back()["k"].get<int>();
      Finding f;
      f.finding = "Fig. 7: Setup 4 stays nearly flat as sensors break, Setup 2 degrades";
      f.paper = "curves only (Setup 2 degrades gracefully, Setup 4 copes very well)";
      f.ours = "k = 0 → " + std::to_string(kmax) + ": Setup 2 " + fmt_num(s2a, 3) + " → " + fmt_num(s2b, 3) +
               ", Setup 4 " + fmt_num(s4a, 3) + " → " + fmt_num(s4b, 3);
      f.verdict = (s4b - s4a) * 10.0 < (s2b - s2a) ? "holds" : "does not hold";
      out.push_back(f);
    }
  }
  return out;
}

}  // namespace rcnav::exp
