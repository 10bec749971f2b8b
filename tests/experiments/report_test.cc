// rcnav reproduce: the report folder, and results equal to running each experiment alone.
#include "rcnav/exp/report.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <filesystem>
#include <fstream>
#include <sstream>

#include "rcnav/exp/kind_reports.h"
#include "rcnav/exp/plot.h"

namespace rcnav::exp {
namespace {

std::string slurp(const std::filesystem::path& p) {
  std::ifstream in(p);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

TEST(Reproduce, WritesReportFiguresAndResultsEqualToSeparateRuns) {
  namespace fs = std::filesystem;
  fs::path dir = fs::temp_directory_path() / "rcnav_reproduce_test";
  fs::remove_all(dir);
  ExecutionContext ctx(2);
  RunContext rc;
  rc.ctx = &ctx;
  ReproduceOptions o;
  o.out_dir = dir.string();
  o.names = {"localisation_e4", "map_e4_targets_colour"};
  o.max_runs = 2;
  auto results = reproduce(o, rc);
  ASSERT_EQ(results.size(), 2u);
  std::string md = slurp(dir / "REPORT.md");
  EXPECT_NE(md.find("## localisation_e4"), std::string::npos);
  EXPECT_NE(md.find("## map_e4_targets_colour"), std::string::npos);
  // the numbers only: this run's times are in TIMINGS.md and timings.json
  EXPECT_EQ(md.find("Whole reproduction"), std::string::npos);
  EXPECT_NE(slurp(dir / "TIMINGS.md").find("Whole reproduction"), std::string::npos);
  EXPECT_TRUE(parse_json(slurp(dir / "timings.json"))["experiments"]["localisation_e4"]["timings"].contains("total_s"));
  for (const auto& r : results) {
    std::string name = r["name"].get<std::string>();
    EXPECT_TRUE(fs::exists(dir / "results" / (name + ".json")));
    const Json stored = parse_json(slurp(dir / "results" / (name + ".json")));
    EXPECT_FALSE(stored.contains("timings")) << name;
    EXPECT_EQ(stored["metrics"], r["metrics"]) << name;
    // every figure the report links exists
    for (const auto& [stem, svg] : find_kind(r["kind"].get<std::string>()).figures(r)) {
      fs::path f = dir / "figures" / (name + "_" + stem + ".svg");
      EXPECT_TRUE(fs::exists(f)) << f;
      EXPECT_NE(md.find("figures/" + name + "_" + stem + ".svg"), std::string::npos);
    }
    // side by side (serial inside each experiment) gives what a separate 1-thread run gives
    Json cfg = load_experiment(name);
    cfg["runs"] = 2;
    ExecutionContext one(1);
    RunContext rc1;
    rc1.ctx = &one;
    Json alone = run_experiment(cfg, rc1);
    EXPECT_EQ(alone["metrics"], r["metrics"]) << name;
    EXPECT_EQ(alone["per_run"], r["per_run"]) << name;
  }
}

TEST(Reproduce, UnknownPresetFailsBeforeAnythingRuns) {
  namespace fs = std::filesystem;
  fs::path dir = fs::temp_directory_path() / "rcnav_reproduce_bad";
  fs::remove_all(dir);
  ExecutionContext ctx(1);
  RunContext rc;
  rc.ctx = &ctx;
  ReproduceOptions o;
  o.out_dir = dir.string();
  o.names = {"localisation_e4", "no_such_preset"};
  try {
    reproduce(o, rc);
    FAIL() << "expected an error";
  } catch (const Error& e) {
    EXPECT_EQ(e.code(), ErrorCode::kNotFound);
  }
  EXPECT_FALSE(fs::exists(dir / "results" / "localisation_e4.json"));
}

// reproduce.json: the bundled start_first presets are all in "order"; a name that is not is an
// error naming the entry
TEST(Reproduce, StartFirstPresetsAreInTheOrder) {
  namespace fs = std::filesystem;
  const PresetPlan plan = preset_plan();
  const std::vector<std::string>& order = plan.order;
  const std::vector<std::string>& first = plan.start_first;
  EXPECT_EQ(order, preset_names());
  EXPECT_FALSE(first.empty());
  for (const std::string& f : first) EXPECT_NE(std::find(order.begin(), order.end(), f), order.end()) << f;
  fs::path dir = fs::temp_directory_path() / "rcnav_reproduce_json";
  fs::create_directories(dir);
  std::ofstream(dir / "reproduce.json") << R"({"order": ["a", "b"], "start_first": ["b", "c"]})";
  try {
    preset_plan(dir.string());
    FAIL() << "expected an error";
  } catch (const Error& e) {
    EXPECT_EQ(e.field(), "reproduce.json.start_first[1]");
  }
  EXPECT_THROW(preset_names(dir.string()), Error);
  fs::remove_all(dir);
}

TEST(SvgPlot, MapsDataToTheAxesAndEscapesText) {
  Series s;
  s.label = "a<b";
  s.x = {0, 10};
  s.y = {0, 10};
  PlotOptions o;
  o.has_xrange = o.has_yrange = true;
  o.xmin = o.ymin = 0;
  o.xmax = o.ymax = 10;
  o.width = 164;   // plot area 164 - 64 - 16 = 84 px wide
  o.height = 148;  // 148 - 16 - 48 = 84 px tall
  std::string svg = svg_plot({s}, o);
  // (0,0) -> (64, 100), (10,10) -> (148, 16)
  EXPECT_NE(svg.find("points=\"64.00,100.00 148.00,16.00 \""), std::string::npos) << svg;
  EXPECT_NE(svg.find("a&lt;b"), std::string::npos);
  EXPECT_EQ(svg.find("a<b"), std::string::npos);
  EXPECT_EQ(svg.find("stroke-dasharray"), std::string::npos);
  // a dashed series: its polyline and its legend swatch (a line, not a box) are dashed
  s.dashed = true;
  s.color = "#123456";
  svg = svg_plot({s}, o);
  EXPECT_NE(svg.find("stroke=\"#123456\" stroke-width=\"1.5\" stroke-dasharray=\"6,3\" points=\"64.00,100.00 148.00,16.00 \""),
            std::string::npos)
      << svg;
  EXPECT_NE(svg.find("stroke=\"#123456\" stroke-width=\"2\" stroke-dasharray=\"6,3\"/>"), std::string::npos) << svg;
  EXPECT_EQ(svg.find("fill=\"#123456\"/>"), std::string::npos) << svg;
}


// ---- the findings table: verdicts computed from hand-made result documents (no experiment runs)

Json result(const std::string& name, const std::string& kind, Json metrics, Json paper) {
  return Json{{"name", name}, {"kind", kind}, {"metrics", metrics},
              {"config", Json{{"runs", 1}, {"paper", paper}}}, {"timings", Json{{"total_s", 0.1}}}};
}
Json s(double mean) { return Json{{"mean", mean}, {"std", 0.0}}; }
// the table row of a finding in md ("" when absent)
std::string row_of(const std::string& md, const std::string& finding) {
  const auto at = md.find("| " + finding);
  return at == std::string::npos ? std::string() : md.substr(at, md.find('\n', at) - at);
}

// metrics.controls of a T-maze result whose sign-removed control gives `removed` tracks
Json controls(double with_sign, double removed, bool clear) {
  return Json{{"sign_removed",
               {{"effective_test", s(removed)},
                {"memory",
                 {{"with_sign", s(with_sign)}, {"sign_removed", s(removed)}, {"clearly_beats", clear}, {"rule", "R"}}}}}};
}

TEST(ReportFindings, VerdictsFollowTheNumbers) {
  std::vector<Json> rs;
  rs.push_back(result("tmaze_e1", "tmaze",
                      {{"test_nmse", s(0.01)}, {"effective_test", s(20.0)}, {"controls", controls(20, 11, true)}},
                      {{"test_nmse", s(0.022)}, {"effective_test", 20}}));
  rs.push_back(result("tmaze_e2", "tmaze",
                      {{"test_nmse", s(0.02)}, {"effective_test", s(19.0)}, {"controls", controls(19, 18.5, false)}},
                      {{"test_nmse", s(0.064)}}));
  rs.push_back(result("tmaze_e3", "tmaze",
                      {{"test_nmse", s(0.05)}, {"effective_test", s(9.0)}, {"controls", controls(9, 9.5, false)}},
                      {{"test_nmse", s(0.312)}, {"effective_test", 8}}));
  // E4 worse than E5: the localisation finding must fail
  rs.push_back(result("localisation_e4", "localisation", {{"nmse", s(1.5)}}, {{"nmse", s(0.025)}}));
  rs.push_back(result("localisation_e5", "localisation", {{"nmse", s(0.9)}}, {{"nmse", s(0.283)}}));
  const std::string md = findings_markdown(rs);
  auto row = [&](const std::string& finding) {
    EXPECT_NE(md.find("| " + finding), std::string::npos) << finding;
    return row_of(md, finding);
  };
  const std::string grows = row("T-maze test error grows from E1 to E3");
  // 5x from E1 to E3, under half of the paper's 14.2x
  EXPECT_NE(grows.find("| holds, weaker |"), std::string::npos) << grows;
  EXPECT_NE(grows.find("E3/E1 = 5x"), std::string::npos) << grows;
  const std::string loses = row("E3 loses effective trajectories");
  EXPECT_NE(loses.find("| holds |"), std::string::npos) << loses;
  EXPECT_NE(loses.find("E3 sign removed 9.5"), std::string::npos) << loses;
  // memory: only E1's sign clearly beats its removal
  const std::string mem = row("The reservoir remembers the sign");
  EXPECT_NE(mem.find("E1 20 vs 11 (yes); E2 19 vs 18.5 (no); E3 9 vs 9.5 (no)"), std::string::npos) << mem;
  EXPECT_NE(mem.find("| holds only in E1 |"), std::string::npos) << mem;
  rs[1]["metrics"]["controls"] = controls(19, 11, true);  // E2 remembers too: the paper's pattern
  EXPECT_NE(row_of(findings_markdown(rs), "The reservoir remembers the sign").find("| holds |"), std::string::npos);
  rs[1]["metrics"]["controls"] = controls(19, 18.5, false);
  rs[0]["metrics"]["controls"] = controls(20, 19, false);  // not even E1
  EXPECT_NE(row_of(findings_markdown(rs), "The reservoir remembers the sign").find("| does not hold |"),
            std::string::npos);
  const std::string loc = row("E4 localisation error");
  EXPECT_NE(loc.find("| does not hold |"), std::string::npos) << loc;
  EXPECT_NE(loc.find("| free run: E4 1.5 vs E5 0.9 |"), std::string::npos) << loc;  // no one-step numbers given
  EXPECT_NE(md.find("E4 60x and E5 3.18x the paper's error"), std::string::npos);
  // without the free-run training presets there is no beyond-the-paper row; with them, its own verdict
  EXPECT_EQ(md.find("Beyond the paper"), std::string::npos);
  rs.push_back(result("localisation_e4_free_run_training", "localisation", {{"nmse", s(0.2)}}, {{"nmse", s(0.025)}}));
  rs.push_back(result("localisation_e5_free_run_training", "localisation", {{"nmse", s(0.8)}}, {{"nmse", s(0.283)}}));
  const std::string md2 = findings_markdown(rs);
  const auto at = md2.find("| Beyond the paper: E4 localisation far below E5's with free-run training");
  ASSERT_NE(at, std::string::npos);
  const std::string cl = md2.substr(at, md2.find('\n', at) - at);
  EXPECT_NE(cl.find("free run: E4 0.2 vs E5 0.8 (4x lower); with teacher-forced training only: E4 1.5, E5 0.9"),
            std::string::npos)
      << cl;
  EXPECT_NE(cl.find("| holds |"), std::string::npos) << cl;
  EXPECT_NE(md2.find("lowers E4's free-run error 7.5x and gives the paper's ordering, but E4 stays 8x the paper's error"),
            std::string::npos);
  // the paper's own finding keeps its verdict, and its explanation cites the free-run training row
  EXPECT_NE(md2.find("does not hold"), std::string::npos);
  EXPECT_NE(md2.find("(free-run training, next row, beyond the paper) E4 falls to 0.2."), std::string::npos);
  EXPECT_EQ(md.find("E4 falls to"), std::string::npos);
  // the beyond-the-paper dream row appears with its preset, with its own verdict
  EXPECT_EQ(md2.find("the dream cycles"), std::string::npos);
  rs.push_back(result("path_e4_free_run_training", "path",
                      {{"periodic_share", 0.8}, {"visits", s(19.6)}, {"distinct_targets", s(2.0)}}, Json::object()));
  const std::string md3 = findings_markdown(rs);
  const auto dream = md3.find("| Beyond the paper: the dream cycles with free-run training and a sin/cos heading");
  ASSERT_NE(dream, std::string::npos);
  const std::string drow = md3.substr(dream, md3.find('\n', dream) - dream);
  EXPECT_NE(drow.find("share of periodic dreams 0.8, target visits per dream 19.6, distinct targets 2 | holds |"),
            std::string::npos)
      << drow;
  // presets absent from the results: their findings are left out
  EXPECT_EQ(md.find("Fig. 7"), std::string::npos);
  EXPECT_EQ(md.find("dream follows"), std::string::npos);
}

// The faulty-sensor, map and path kinds' findings (faulty_sensors_findings.cc, map_findings.cc,
// path_findings.cc), and every kind's rows in the order of kind_findings().
TEST(ReportFindings, EachKindChecksItsOwnPresetsInKindOrder) {
  std::vector<Json> rs;
  rs.push_back(result("path_e4", "path", {{"periodic_share", 0.2}, {"visits", s(3.0)}, {"steps_close", s(150.0)}},
                      Json::object()));
  rs.push_back(result("map_e4_targets_colour", "map", {{"generated_map", {{"mean", s(5.0)}, {"within", s(0.9)}}}},
                      Json::object()));
  rs.push_back(result("map_e4_targets_nocolour", "map", {{"generated_map", {{"mean", s(20.0)}, {"within", s(0.4)}}}},
                      Json::object()));
  // Setup 4 rises by 0.1, Setup 2 by 1.9: flat enough (10 x 0.1 < 1.9)
  rs.push_back(result("faulty_sensors_e5", "faulty_sensors",
                      {{"curve", Json::array({Json{{"k", 0}, {"setup2", s(0.1)}, {"setup4", s(0.1)}},
                                              Json{{"k", 17}, {"setup2", s(2.0)}, {"setup4", s(0.2)}}})}},
                      Json::object()));
  rs.push_back(result("localisation_e4", "localisation", {{"nmse", s(0.02)}}, {{"nmse", s(0.025)}}));
  rs.push_back(result("localisation_e5", "localisation", {{"nmse", s(0.3)}}, {{"nmse", s(0.283)}}));
  std::string md = findings_markdown(rs);
  const std::string fs = row_of(md, "Fig. 7: Setup 4 stays nearly flat");
  EXPECT_NE(fs.find("| free run k = 0 → 17: Setup 2 0.1 → 2, Setup 4 0.1 → 0.2 | holds |"), std::string::npos) << fs;
  const std::string mp = row_of(md, "Fig. 11: colour inputs remove the shifted walls");
  EXPECT_NE(mp.find("mean distance to the walls 5 (colour) vs 20 d.u. (none); share within tolerance 0.9 vs 0.4 | holds |"),
            std::string::npos)
      << mp;
  const std::string pe = row_of(md, "The dream follows a cyclic path");
  EXPECT_NE(pe.find("share of periodic dreams 0.2, target visits per dream 3, dream within 100 d.u. of the real path "
                    "for 150 samples | partly |"),
            std::string::npos)
      << pe;
  EXPECT_NE(md.find("- **The dream follows a cyclic path through the targets** (partly): The same gap"), std::string::npos);
  EXPECT_NE(row_of(md, "E4 localisation error").find("| holds |"), std::string::npos);  // 0.02 x 3 <= 0.3
  // documents with both modes: the free run decides (the paper's mode), the one step is shown beside it
  rs[4]["metrics"] = Json{{"nmse", s(0.02)}, {"free_run", {{"nmse", s(0.02)}}}, {"one_step", {{"nmse", s(0.004)}}}};
  rs[5]["metrics"] = Json{{"nmse", s(0.3)}, {"free_run", {{"nmse", s(0.3)}}}, {"one_step", {{"nmse", s(0.05)}}}};
  EXPECT_NE(findings_markdown(rs).find("| free run: E4 0.02 vs E5 0.3; one step (teacher-forced): E4 0.004 vs E5 0.05 | "
                                       "holds (free run); one step: holds |"),
            std::string::npos)
      << row_of(findings_markdown(rs), "E4 localisation error");
  // each mode its own verdict: one step E4 0.2 vs E5 0.1 reverses the ordering
  rs[4]["metrics"]["one_step"]["nmse"] = s(0.2);
  rs[5]["metrics"]["one_step"]["nmse"] = s(0.1);
  EXPECT_NE(row_of(findings_markdown(rs), "E4 localisation error").find("| holds (free run); one step: does not hold |"),
            std::string::npos)
      << row_of(findings_markdown(rs), "E4 localisation error");
  // rows by kind, whatever the order of the results: localisation, faulty sensors, map, path
  const auto loc = md.find("| E4 localisation error"), fsr = md.find("| Fig. 7"), map = md.find("| Fig. 11"),
             path = md.find("| The dream follows");
  EXPECT_LT(loc, fsr);
  EXPECT_LT(fsr, map);
  EXPECT_LT(map, path);
  // Setup 4 rising as much as Setup 2: the finding fails
  rs[3]["metrics"]["curve"][1]["setup4"] = s(2.0);
  md = findings_markdown(rs);
  EXPECT_NE(row_of(md, "Fig. 7").find("| does not hold |"), std::string::npos);
  // with the one-step curve beside it, each mode gets its verdict (one step: 10 x 0.05 < 1.0)
  rs[3]["metrics"]["curve"][0]["setup2_one_step"] = s(0.05);
  rs[3]["metrics"]["curve"][0]["setup4_one_step"] = s(0.05);
  rs[3]["metrics"]["curve"][1]["setup2_one_step"] = s(1.05);
  rs[3]["metrics"]["curve"][1]["setup4_one_step"] = s(0.1);
  md = findings_markdown(rs);
  EXPECT_NE(row_of(md, "Fig. 7").find("; one step k = 0 → 17: Setup 2 0.05 → 1.05, Setup 4 0.05 → 0.1 | does not hold "
                                      "(free run); one step: holds |"),
            std::string::npos)
      << row_of(md, "Fig. 7");
  EXPECT_EQ(kind_findings().size(), 5u);
}

// Documents with both test modes: Fig. 11 gets a verdict per mode (each from its own numbers), the
// dream rows keep the dream's verdict, say why, and show the one-step error beside it.
TEST(ReportFindings, MapAndDreamRowsShowBothModes) {
  auto map_doc = [](const std::string& name, double free_mean, double free_within, double os_mean, double os_within) {
    const Json g = {{"mean", s(free_mean)}, {"within", s(free_within)}};
    return result(name, "map",
                  {{"generated_map", g},
                   {"free_run", {{"generated_map", g}}},
                   {"one_step", {{"generated_map", {{"mean", s(os_mean)}, {"within", s(os_within)}}}}}},
                  Json::object());
  };
  std::vector<Json> rs = {map_doc("map_e4_targets_colour", 12.4, 0.61, 4.0, 0.9),
                          map_doc("map_e4_targets_nocolour", 18.9, 0.43, 6.0, 0.8)};
  std::string mp = row_of(findings_markdown(rs), "Fig. 11: colour inputs remove the shifted walls");
  EXPECT_NE(mp.find("| free run: mean distance to the walls 12.4 (colour) vs 18.9 d.u. (none); share within tolerance "
                    "0.61 vs 0.43; one step (teacher-forced): mean distance 4 vs 6 d.u., share within 0.9 vs 0.8 | "
                    "holds (free run); one step: holds |"),
            std::string::npos)
      << mp;
  // each mode decides its own verdict: the one step reversed, then the free run reversed
  rs[0]["metrics"]["one_step"]["generated_map"]["mean"] = s(7.0);
  mp = row_of(findings_markdown(rs), "Fig. 11");
  EXPECT_NE(mp.find("| holds (free run); one step: does not hold |"), std::string::npos) << mp;
  rs[0]["metrics"]["one_step"]["generated_map"]["mean"] = s(4.0);
  rs[0]["metrics"]["generated_map"]["mean"] = s(20.0);
  mp = row_of(findings_markdown(rs), "Fig. 11");
  EXPECT_NE(mp.find("| does not hold (free run); one step: holds |"), std::string::npos) << mp;

  auto path_doc = [](const std::string& name, double share, double visits) {
    return result(name, "path",
                  {{"periodic_share", share},
                   {"visits", s(visits)},
                   {"steps_close", s(12.0)},
                   {"distinct_targets", s(2.0)},
                   {"free_run", {{"test_nmse", {{"pose", s(1.1)}}}, {"mean_pose_error", s(733.0)}}},
                   {"one_step", {{"test_nmse", {{"pose", s(0.002)}}}, {"mean_pose_error", s(9.5)}}}},
                  Json::object());
  };
  rs = {path_doc("path_e4", 0.0, 0.0), path_doc("path_e4_free_run_training", 0.9, 20.4)};
  const std::string md = findings_markdown(rs);
  const std::string pe = row_of(md, "The dream follows a cyclic path");
  EXPECT_NE(pe.find("dream within 100 d.u. of the real path for 12 samples; a cycle exists only in free run, so the "
                    "verdict is the dream's; pose NMSE over the test rows 1.1 (dream) vs 0.002 one step "
                    "(teacher-forced, the reference), mean position error 733 vs 9.5 d.u. | does not hold |"),
            std::string::npos)
      << pe;
  const std::string pf = row_of(md, "Beyond the paper: the dream cycles");
  EXPECT_NE(pf.find("distinct targets 2; a cycle exists only in free run, so the verdict is the dream's; pose NMSE over "
                    "the test rows 1.1 (dream) vs 0.002 one step (teacher-forced, the reference), mean position error "
                    "733 vs 9.5 d.u. | holds |"),
            std::string::npos)
      << pf;
}

}  // namespace
}  // namespace rcnav::exp
