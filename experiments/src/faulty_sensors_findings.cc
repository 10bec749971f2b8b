// faulty_sensors_findings.cc — The paper's findings that the faulty-sensor kind (faulty_sensors.cc)
// checks: Fig. 7: Setup 4 stays nearly flat as sensors break while Setup 2 degrades
// (faulty_sensors_e5), in both test modes (free run, the verdict's first part, and one step). Each check runs only when its presets are among the results;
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
      const int kmax = c.back()["k"].get<int>();
      // per mode ("" free run, "_one_step" one step): the curve's ends and whether Setup 4's rise is
      // under a tenth of Setup 2's
      struct Ends {
        double s2a = NAN, s2b = NAN, s4a = NAN, s4b = NAN;
        bool holds() const { return (s4b - s4a) * 10.0 < (s2b - s2a); }
        std::string text(int kmax) const {
          return "k = 0 → " + std::to_string(kmax) + ": Setup 2 " + fmt_num(s2a, 3) + " → " + fmt_num(s2b, 3) +
                 ", Setup 4 " + fmt_num(s4a, 3) + " → " + fmt_num(s4b, 3);
        }
      };
      auto ends = [&](const std::string& sfx) {
        Ends e;
        if (!c.front().contains("setup2" + sfx)) return e;
        e.s2a = c.front()["setup2" + sfx]["mean"].get<double>(), e.s2b = c.back()["setup2" + sfx]["mean"].get<double>();
        e.s4a = c.front()["setup4" + sfx]["mean"].get<double>(), e.s4b = c.back()["setup4" + sfx]["mean"].get<double>();
        return e;
      };
      const Ends fr = ends(""), os = ends("_one_step");
      const bool has_os = std::isfinite(os.s2a);
      Finding f;
      f.finding = "Fig. 7: Setup 4 stays nearly flat as sensors break, Setup 2 degrades";
      f.paper = "curves only (Setup 2 degrades gracefully, Setup 4 copes very well)";
      f.ours = "free run " + fr.text(kmax) + (has_os ? "; one step " + os.text(kmax) : std::string());
      f.verdict = mode_verdict(fr.holds() ? "holds" : "does not hold",
                               has_os ? (os.holds() ? "holds" : "does not hold") : "");
      out.push_back(f);
    }
  }
  return out;
}

}  // namespace rcnav::exp
