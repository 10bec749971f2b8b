// Users' datasets through the service: POST /v1/datasets (CSV, .npy, .npz), content-addressed
// ids, download, delete, and train / evaluate / dream on a table of columns.
#include <cmath>
#include <filesystem>
#include <functional>
#include <thread>
#include <set>
#include <sstream>

#include "rcnav/core/npy.h"
#include "rcnav/data/table.h"
#include "rcnav/esn/tasks.h"
#include "rcnav/server/job_configs.h"
#include "rcnav/server/job_kinds.h"
#include "server_fixture.h"

namespace rcnav::server::testing {
namespace {

void expect_error(const httplib::Result& r, int status, const std::string& code, const std::string& field,
                  const std::string& message_part = "") {
  ASSERT_TRUE(r);
  EXPECT_EQ(r->status, status) << r->body;
  Json j = Json::parse(r->body);
  EXPECT_EQ(j["error"].value("code", "?"), code) << r->body;
  EXPECT_EQ(j["error"].value("field", "?"), field) << r->body;
  if (!message_part.empty()) {
    EXPECT_NE(j["error"].value("message", "").find(message_part), std::string::npos) << r->body;
  }
}

// u = sin(0.05 t), y = u one step later: a generator a feedback reservoir learns
std::string sine_csv(int rows) {
  std::ostringstream s;
  s << "t,u,y\n";
  s.precision(17);
  for (int t = 0; t < rows; ++t) s << t << "," << std::sin(0.05 * t) << "," << std::sin(0.05 * (t + 1)) << "\n";
  return s.str();
}

httplib::Result upload(TestServer& s, const std::string& query, const std::string& body,
                       const std::string& type = "text/csv") {
  return s.client->Post(("/v1/datasets" + query).c_str(), body, type.c_str());
}

TEST(Datasets, CsvUploadIsContentAddressedDownloadableAndDeletable) {
  TempDir dir;
  TestServer s(test_options(dir.str()));
  const std::string csv = sine_csv(300);
  auto r = upload(s, "?inputs=u&outputs=y&name=sine", csv);
  ASSERT_TRUE(r);
  ASSERT_EQ(r->status, 201) << r->body;
  Json d = Json::parse(r->body);
  const std::string id = d["id"];
  EXPECT_EQ(id.rfind("ds_", 0), 0u);
  EXPECT_EQ(id.size(), 19u);
  EXPECT_TRUE(d["created"].get<bool>());
  EXPECT_EQ(r->get_header_value("Location"), "/v1/datasets/" + id);
  EXPECT_EQ(d["meta"]["columns"], Json({"t", "u", "y"}));
  EXPECT_EQ(d["meta"]["rows"], 300);
  EXPECT_EQ(d["meta"]["inputs"], Json({"u"}));
  EXPECT_EQ(d["meta"]["name"], "sine");
  EXPECT_EQ(d["meta"]["sha256"].get<std::string>().substr(0, 16), id.substr(3));
  // the same bytes and roles: the same id, nothing new stored
  r = upload(s, "?inputs=u&outputs=y&name=sine", csv);
  ASSERT_EQ(r->status, 200) << r->body;
  EXPECT_EQ(Json::parse(r->body)["id"], id);
  EXPECT_FALSE(Json::parse(r->body)["created"].get<bool>());
  // other roles: another dataset
  r = upload(s, "?inputs=t&outputs=y", csv);
  ASSERT_EQ(r->status, 201) << r->body;
  EXPECT_NE(Json::parse(r->body)["id"], id);
  EXPECT_EQ(s.get_json("/v1/datasets")["total"], 2);
  // the download is the stored table, readable as an .npz (what numpy reads)
  auto dl = s.client->Get(("/v1/datasets/" + id + "/download").c_str());
  ASSERT_TRUE(dl);
  ASSERT_EQ(dl->status, 200);
  EXPECT_EQ(dl->get_header_value("Content-Type"), "application/octet-stream");
  EXPECT_NE(dl->get_header_value("Content-Disposition").find(id + ".npz"), std::string::npos);
  auto z = parse_npz(dl->body, "download");
  ASSERT_EQ(z.at("values").shape, (std::vector<std::size_t>{300, 3}));
  const std::vector<double> v = z.at("values").to_doubles();
  EXPECT_EQ(v[3 * 7 + 1], std::sin(0.05 * 7));  // %.17g in the CSV reads back to the same double
  // delete: gone from the list, the file and its routes
  auto del = s.client->Delete(("/v1/datasets/" + id).c_str());
  ASSERT_TRUE(del);
  EXPECT_EQ(del->status, 200) << del->body;
  EXPECT_EQ(s.get_json("/v1/datasets")["total"], 1);
  s.get_json("/v1/datasets/" + id, 404);
  expect_error(s.client->Get(("/v1/datasets/" + id + "/download").c_str()), 404, "not_found", "id");
  expect_error(s.client->Delete(("/v1/datasets/" + id).c_str()), 404, "not_found", "id");
  EXPECT_FALSE(std::filesystem::exists(std::filesystem::path(dir.str()) / "datasets" / (id + ".npz")));
}

TEST(Datasets, NpyAndNpzBodiesBecomeNamedColumns) {
  TempDir dir;
  TestServer s(test_options(dir.str()));
  const float m[] = {1, 2, 3, 4, 5, 6};
  auto r = upload(s, "?columns=a,b&outputs=b", npy_bytes(NpyArray::from(m, {3, 2})), "application/octet-stream");
  ASSERT_EQ(r->status, 201) << r->body;
  EXPECT_EQ(Json::parse(r->body)["meta"]["columns"], Json({"a", "b"}));
  EXPECT_EQ(Json::parse(r->body)["meta"]["source"], "npy");
  expect_error(upload(s, "?columns=a", npy_bytes(NpyArray::from(m, {3, 2})), "application/octet-stream"), 400,
               "invalid_argument", "columns", "1 names for the 2 columns");
  expect_error(upload(s, "?columns=a,b", sine_csv(5)), 400, "invalid_argument", "columns", ".npy only");
}

TEST(Datasets, BadFilesAndRequestsGetA4xxNamingWhere) {
  TempDir dir;
  ServiceOptions o = test_options(dir.str());
  o.limits.max_dataset_bytes = 4096;
  TestServer s(o);
  expect_error(upload(s, "", "a,b\n1,2\n3,oops\n"), 400, "invalid_argument", "body",
               "line 3 (byte 8), column 'b' (byte 10): 'oops' is not a number");
  expect_error(upload(s, "", "a,b\n1,2\n", "text/plain"), 415, "unsupported_media_type", "Content-Type");
  expect_error(upload(s, "", "a,b\n1,2\n", "application/x-www-form-urlencoded"), 415, "unsupported_media_type",
               "Content-Type");
  expect_error(upload(s, "?inputs=a,zz", "a,b\n1,2\n"), 400, "invalid_argument", "inputs[1]", "no column 'zz'");
  expect_error(upload(s, "?sequence=a&inputs=a", "a,b\n1,2\n"), 400, "invalid_argument", "sequence");
  expect_error(upload(s, "?format=xls", "a,b\n1,2\n"), 400, "invalid_argument", "format");
  expect_error(upload(s, "?colour=1", "a,b\n1,2\n"), 400, "invalid_argument", "colour");
  expect_error(upload(s, "", std::string(5000, '1')), 413, "payload_too_large", "body");
  expect_error(upload(s, "", "PK\x03\x04 not a zip", "application/octet-stream"), 400, "invalid_argument", "body");
  expect_error(upload(s, "", std::string("\x93NUMPY\x01\x00\x10\x00{'descr': '<f8'}", 24), "application/octet-stream"), 400,
               "invalid_argument", "body");
  EXPECT_EQ(s.get_json("/v1/datasets")["total"], 0);
  // every upload was spooled to a temporary file beside the datasets and removed: none is left,
  // refused or stored (the stored one is its id's .npz)
  auto files = [&] {
    std::vector<std::string> names;
    for (const auto& e : std::filesystem::directory_iterator(dir.str() + "/datasets")) names.push_back(e.path().filename().string());
    return names;
  };
  EXPECT_TRUE(files().empty()) << files().size();
  auto ok = upload(s, "", "a,b\n1,2\n3,4\n");
  ASSERT_EQ(ok->status, 201) << ok->body;
  EXPECT_EQ(files(), std::vector<std::string>{Json::parse(ok->body)["id"].get<std::string>() + ".npz"});
  // the server is still up
  s.get_json("/healthz");
}

TEST(Datasets, TrainEvaluateAndDreamOnATableOfColumns) {
  TempDir dir;
  TestServer s(test_options(dir.str()));
  auto r = upload(s, "?inputs=u&outputs=y", sine_csv(1500));
  ASSERT_EQ(r->status, 201) << r->body;
  const std::string ds = Json::parse(r->body)["id"];
  // the roles given at upload are the defaults: u -> y, one step ahead
  Json train = s.wait_for(s.submit({{"kind", "train"}, {"dataset", ds}, {"reservoir", {{"size", 40}, {"seed", 3}}},
                                    {"washout", 50}, {"end", 1000}}));
  ASSERT_EQ(train["state"], "succeeded") << train.dump();
  const std::string model = train["metrics"]["model"];
  Json meta = s.get_json("/v1/models/" + model)["meta"];
  EXPECT_EQ(meta["input_columns"], Json({"u"}));
  EXPECT_EQ(meta["output_columns"], Json({"y"}));
  EXPECT_TRUE(meta["pose"].is_null());
  // the model as one .npz: its arrays and the meta with its columns
  auto dl = s.client->Get(("/v1/models/" + model + "/download").c_str());
  ASSERT_TRUE(dl);
  ASSERT_EQ(dl->status, 200) << dl->body;
  auto z = parse_npz(dl->body, "model download");
  EXPECT_EQ(z.at("w_out").shape, (std::vector<std::size_t>{1, 40 + 1 + 1}));  // state, input, bias
  EXPECT_EQ(z.at("w_in").shape, (std::vector<std::size_t>{40, 1}));
  EXPECT_EQ(z.at("w_res_indptr").size(), 41u);
  const std::string mtext(z.at("meta").data.begin(), z.at("meta").data.end());
  const Json mm = Json::parse(mtext);
  EXPECT_EQ(mm["format"], "rcnav.model.npz");
  EXPECT_EQ(mm["stored"]["input_columns"], Json({"u"}));
  EXPECT_EQ(mm["model"]["readout"]["lambda"], train["metrics"]["lambda"]);
  expect_error(s.client->Get("/v1/models/mdl_none/download"), 404, "not_found", "id");
  Json ev = s.wait_for(s.submit({{"kind", "evaluate"}, {"model", model}, {"dataset", ds}, {"begin", 1000}}));
  ASSERT_EQ(ev["state"], "succeeded") << ev.dump();
  EXPECT_LT(ev["metrics"]["nmse"].get<double>(), 1e-4);
  Json result = s.get_json("/v1/jobs/" + ev["id"].get<std::string>() + "/result");
  EXPECT_EQ(result["arrays"]["desired"]["y"].size(), 399u);  // rows 1000..1499 less the 100 warm-up steps and the last
  EXPECT_EQ(result["thinning"]["every"], 1);
  EXPECT_FALSE(result.contains("full_arrays"));
  // a generator: no inputs, u fed back; it dreams the sine
  Json gen = s.wait_for(s.submit({{"kind", "train"}, {"dataset", ds}, {"inputs", Json::array()}, {"outputs", {"u"}},
                                  {"reservoir", {{"size", 80}, {"seed", 1}, {"feedback", true}}}, {"washout", 50},
                                  {"end", 1000}, {"readout", {{"cv", nullptr}, {"ridge", {{"lambda", 1e-6}}}}}}));
  ASSERT_EQ(gen["state"], "succeeded") << gen.dump();
  Json dream = s.wait_for(s.submit({{"kind", "dream"}, {"model", gen["metrics"]["model"]}, {"dataset", ds},
                                    {"prefix", 500}, {"steps", 200}}));
  ASSERT_EQ(dream["state"], "succeeded") << dream.dump();
  EXPECT_LT(dream["metrics"]["nmse"].get<double>(), 1e-2);
  EXPECT_TRUE(dream["metrics"]["diverged_at"].is_null());
  // a column the table lacks, robot channels, broken sensors: 400s naming the field
  expect_error(s.post("/v1/jobs", Json({{"kind", "train"}, {"dataset", ds}, {"outputs", {"x_norm"}}}).dump()), 400,
               "invalid_argument", "outputs[0]", "no column 'x_norm'");
  expect_error(s.post("/v1/jobs", Json({{"kind", "evaluate"}, {"model", model}, {"dataset", ds}, {"broken_sensors", {1}}}).dump()),
               400, "invalid_argument", "broken_sensors");
}

TEST(Datasets, ThinnedArraysSayHowAndFullOnesAreAStoredTable) {
  TempDir dir;
  TestServer s(test_options(dir.str()));
  auto r = upload(s, "?inputs=u&outputs=y", sine_csv(9000));
  ASSERT_EQ(r->status, 201) << r->body;
  const std::string ds = Json::parse(r->body)["id"];
  // a table's rows are charged by its columns (4 x 8 bytes each while loading), not as robot rows
  const Limits limits;
  const JobContext ctx{limits, s.service->store()};
  const TrainJob tj = TrainJob::from_json({{"kind", "train"}, {"dataset", ds}, {"reservoir", {{"size", 20}}}}, ctx);
  EXPECT_EQ(tj.cost().bytes_by_field.at("dataset"), 9000.0 * 3 * 32);
  Json train = s.wait_for(s.submit({{"kind", "train"}, {"dataset", ds}, {"reservoir", {{"size", 20}, {"seed", 3}}},
                                    {"washout", 50}, {"end", 1000}, {"readout", {{"cv", nullptr}}}}));
  ASSERT_EQ(train["state"], "succeeded") << train.dump();
  const std::string model = train["metrics"]["model"];
  // 8899 scored rows: every 3rd row and the last, as the thinning says
  Json ev = s.wait_for(s.submit({{"kind", "evaluate"}, {"model", model}, {"dataset", ds}, {"arrays", "full"}}));
  ASSERT_EQ(ev["state"], "succeeded") << ev.dump();
  Json result = s.get_json("/v1/jobs/" + ev["id"].get<std::string>() + "/result");
  const Json& th = result["thinning"];
  EXPECT_EQ(th["rows"], 8899);
  EXPECT_EQ(th["every"], 3);
  EXPECT_EQ(th["points"], result["arrays"]["predicted"]["y"].size());
  EXPECT_EQ(th["points"], 2967);  // rows 0, 3, ..., 8898: 2967, the last among them
  // the full series: a table dataset of the job, every row, downloadable
  const Json& full = result["full_arrays"];
  EXPECT_EQ(full["columns"], Json({"predicted_y", "desired_y"}));
  EXPECT_EQ(full["rows"], 8899);
  Json d = s.get_json("/v1/datasets/" + full["dataset"].get<std::string>());
  EXPECT_EQ(d["job_id"], ev["id"]);
  auto dl = s.client->Get(full["url"].get<std::string>().c_str());
  ASSERT_TRUE(dl);
  ASSERT_EQ(dl->status, 200);
  auto z = parse_npz(dl->body, "full arrays");
  ASSERT_EQ(z.at("values").shape, (std::vector<std::size_t>{8899, 2}));
  const std::vector<double> v = z.at("values").to_doubles();
  // the thinned points are the full series' rows 0, 3, 6, ...
  EXPECT_EQ(v[3 * 2 + 0], result["arrays"]["predicted"]["y"][1].get<double>());
  EXPECT_EQ(v[8898 * 2 + 1], result["arrays"]["desired"]["y"].back().get<double>());
  expect_error(s.post("/v1/jobs", Json({{"kind", "evaluate"}, {"model", model}, {"dataset", ds}, {"arrays", "all"}}).dump()),
               400, "invalid_argument", "arrays");
}

TEST(Datasets, ADatasetAQueuedJobUsesCannotBeDeleted) {
  TempDir dir;
  TestServer s(test_options(dir.str()));  // one worker
  auto r = upload(s, "?inputs=u&outputs=y", sine_csv(400));
  const std::string ds = Json::parse(r->body)["id"];
  const std::string busy = s.submit({{"kind", "experiment"}, {"config", test_experiment(1, 3000)}});
  s.wait_for(busy, "running");
  const std::string queued = s.submit({{"kind", "train"}, {"dataset", ds}, {"reservoir", {{"size", 20}}}, {"washout", 10}});
  expect_error(s.client->Delete(("/v1/datasets/" + ds).c_str()), 409, "conflict", "id", queued);
  s.client->Delete(("/v1/jobs/" + queued).c_str());
  s.client->Delete(("/v1/jobs/" + busy).c_str());
  s.wait_for(busy);
  EXPECT_EQ(s.client->Delete(("/v1/datasets/" + ds).c_str())->status, 200);
}

}  // namespace
}  // namespace rcnav::server::testing

namespace rcnav::server::testing {
namespace {

Json task_dataset(TestServer& s, const Json& spec, int expect = 201) {
  auto r = s.post("/v1/datasets/tasks", spec.dump());
  EXPECT_TRUE(r);
  if (!r) return Json();
  EXPECT_EQ(r->status, expect) << r->body;
  return Json::parse(r->body);
}

TEST(TaskDatasets, EachTaskIsTheEnginesSeriesWithItsRolesAndMetrics) {
  TempDir dir;
  TestServer s(test_options(dir.str()));
  // the stored columns are the engine's generators, value for value
  struct Case {
    Json spec;
    esn::TaskData d;
    std::vector<std::string> columns, inputs, outputs;
  };
  const std::vector<Case> cases = {
      {{{"task", "mackey_glass"}, {"length", 600}, {"seed", 4}}, esn::mackey_glass(600, 4), {"x"}, {"x"}, {"x"}},
      {{{"task", "lorenz63"}, {"length", 500}, {"seed", 2}, {"sample_every", 2}}, esn::lorenz63(500, 2, 2),
       {"x", "y", "z"}, {"x", "y", "z"}, {"x", "y", "z"}},
      {{{"task", "narma"}, {"order", 30}, {"length", 700}, {"seed", 5}}, esn::narma(30, 700, 5), {"u", "y"}, {"u"}, {"y"}},
      {{{"task", "memory_capacity"}, {"max_delay", 3}, {"length", 300}, {"seed", 6}}, esn::memory_capacity_task(300, 3, 6),
       {"u", "y_1", "y_2", "y_3"}, {"u"}, {"y_1", "y_2", "y_3"}},
      {{{"task", "sine"}, {"period", 25}, {"length", 200}}, esn::sine_task(200, 25), {"y"}, {}, {"y"}},
  };
  for (const Case& c : cases) {
    Json d = task_dataset(s, c.spec);
    const std::string id = d["id"];
    EXPECT_EQ(d["meta"]["columns"], Json(c.columns)) << c.spec;
    EXPECT_EQ(d["meta"]["inputs"], Json(c.inputs)) << c.spec;
    EXPECT_EQ(d["meta"]["outputs"], Json(c.outputs)) << c.spec;
    EXPECT_EQ(d["meta"]["task"]["task"], c.spec["task"]);
    EXPECT_TRUE(d["meta"]["task"]["metrics"].is_array());
    auto dl = s.client->Get(("/v1/datasets/" + id + "/download").c_str());
    auto z = parse_npz(dl->body, "task");
    const std::vector<double> v = z.at("values").to_doubles();
    ASSERT_EQ(v.size(), static_cast<std::size_t>(c.d.length) * c.columns.size()) << c.spec;
    const std::size_t C = c.columns.size();
    for (int t = 0; t < c.d.length; t += 37) {
      std::size_t col = 0;
      if (!c.inputs.empty()) {
        for (int i = 0; i < c.d.inputs; ++i) EXPECT_EQ(v[t * C + col++], c.d.u[t * c.d.inputs + i]) << c.spec << " row " << t;
      }
      if (c.inputs != c.outputs) {
        for (int o = 0; o < c.d.outputs; ++o) EXPECT_EQ(v[t * C + col++], c.d.y[t * c.d.outputs + o]) << c.spec << " row " << t;
      }
    }
    // the same spec: the same id
    EXPECT_EQ(task_dataset(s, c.spec, 200)["id"], id);
  }
  expect_error(s.post("/v1/datasets/tasks", R"({"task": "henon"})"), 400, "invalid_argument", "task");
  expect_error(s.post("/v1/datasets/tasks", R"({"task": "narma", "order": 1})"), 400, "invalid_argument", "order");
  expect_error(s.post("/v1/datasets/tasks", R"({"task": "sine", "max_delay": 3})"), 400, "invalid_argument", "max_delay");
  expect_error(s.post("/v1/datasets/tasks", R"({"task": "sine", "length": 2000000000})"), 400, "invalid_argument", "length");
}

// The memory capacity of a trained readout against a control without the reservoir's memory
// (the state dropped: the readout sees only the current input), and the valid time of a
// Lorenz dream in Lyapunov times.
TEST(TaskDatasets, EvaluateAndDreamReportTheTasksUsualMetrics) {
  TempDir dir;
  TestServer s(test_options(dir.str()));
  const std::string mc = task_dataset(s, {{"task", "memory_capacity"}, {"max_delay", 20}, {"length", 3000}, {"seed", 3}})["id"];
  auto mc_of = [&](const Json& features) {
    Json train = s.wait_for(s.submit({{"kind", "train"}, {"dataset", mc}, {"reservoir", {{"size", 100}, {"seed", 2}, {"spectral_radius", 0.9}}},
                                      {"washout", 100}, {"end", 2000}, {"readout", {{"features", features}}}}));
    EXPECT_EQ(train["state"], "succeeded") << train.dump();
    Json ev = s.wait_for(s.submit({{"kind", "evaluate"}, {"model", train["metrics"]["model"]}, {"dataset", mc}, {"begin", 2000}}));
    EXPECT_EQ(ev["state"], "succeeded") << ev.dump();
    Json result = s.get_json("/v1/jobs/" + ev["id"].get<std::string>() + "/result");
    EXPECT_EQ(result["arrays"]["memory_curve"]["x"].size(), 20u);
    return ev["metrics"]["task"]["memory_capacity"];
  };
  Json with = mc_of({{"state", true}, {"input", true}, {"bias", true}});
  Json without = mc_of({{"state", false}, {"input", true}, {"bias", true}});
  const double m = with["total"].get<double>(), m0 = without["total"].get<double>();
  // delay 1 from the state alone: a reservoir of 100 units recalls the last inputs almost exactly
  EXPECT_GT(with["per_delay"][0].get<double>(), 0.9);
  EXPECT_GT(m, 5.0);
  EXPECT_LE(m, 20.0);
  // the control has no memory of past inputs (i.i.d. inputs): its capacity is ~0
  EXPECT_LT(m0, 0.1);
  // Lorenz: a feedback generator's dream reports its valid time in samples, time and Lyapunov times
  const std::string lz = task_dataset(s, {{"task", "lorenz63"}, {"length", 3000}, {"seed", 1}, {"sample_every", 2}})["id"];
  Json gen = s.wait_for(s.submit({{"kind", "train"}, {"dataset", lz}, {"inputs", Json::array()},
                                  {"reservoir", {{"size", 200}, {"seed", 1}, {"feedback", true}}}, {"washout", 100},
                                  {"end", 2000}}));
  ASSERT_EQ(gen["state"], "succeeded") << gen.dump();
  Json dream = s.wait_for(s.submit({{"kind", "dream"}, {"model", gen["metrics"]["model"]}, {"dataset", lz},
                                    {"prefix", 2000}, {"steps", 500}}));
  ASSERT_EQ(dream["state"], "succeeded") << dream.dump();
  const Json vt = dream["metrics"]["task"]["valid_time"];
  const int rows = vt["rows"];
  EXPECT_GE(rows, 0);
  EXPECT_LE(rows, 500);
  EXPECT_DOUBLE_EQ(vt["time"].get<double>(), rows * 0.02);
  EXPECT_DOUBLE_EQ(vt["lyapunov_times"].get<double>(), rows * 0.02 * esn::kLorenzLyapunov);
}

}  // namespace
}  // namespace rcnav::server::testing

namespace rcnav::server::testing {
namespace {

Json sweep_body(const std::string& ds) {
  return {{"kind", "sweep"}, {"dataset", ds}, {"inputs", Json::array()}, {"outputs", {"x"}},
          {"reservoir", {{"size", 40}, {"seed", 3}, {"feedback", true}}}, {"washout", 50}, {"end", 1500},
          {"readout", {{"cv", nullptr}, {"ridge", {{"lambda", 1e-6}}}}},
          {"grid", {{"spectral_radius", {0.6, 0.95}}, {"leak_rate", {0.5, 1.0}}}}, {"seeds", 2},
          {"test_end", 1900}, {"mode", "free"}, {"warmup", 50}};
}

// a leaderboard without its one measured (non-deterministic) number, the trials' wall time
Json without_wall_time(Json board) {
  for (Json& e : board) e["cost"].erase("wall_seconds");
  return board;
}

// A trial of sweep_body by hand: the train job of `reservoir` on its rows [0, 1500) with λ (its
// model's id), then an evaluate of that model on rows [1500, end) with its warm-up (the job's metrics)
std::string train_by_hand(TestServer& s, const std::string& mg, const Json& reservoir, const Json& lambda = 1e-6) {
  Json t = s.wait_for(s.submit({{"kind", "train"}, {"dataset", mg}, {"inputs", Json::array()}, {"outputs", {"x"}},
                                {"reservoir", reservoir}, {"washout", 50}, {"end", 1500},
                                {"readout", {{"cv", nullptr}, {"ridge", {{"lambda", lambda}}}}}}));
  EXPECT_EQ(t["state"], "succeeded") << t.dump();
  return t["metrics"].value("model", "");
}
Json evaluate_by_hand(TestServer& s, const std::string& mg, const std::string& model, const std::string& mode,
                      std::int64_t end = 1900) {
  Json ev = s.wait_for(s.submit({{"kind", "evaluate"}, {"model", model}, {"dataset", mg}, {"mode", mode},
                                 {"begin", 1500}, {"end", end}, {"warmup", 50}}));
  EXPECT_EQ(ev["state"], "succeeded") << ev.dump();
  return ev["metrics"];
}

// A sweep's every trial is what a train job and a free evaluate of the same reservoir give, its
// leaderboard is sorted and the same for any thread count, and its best model is stored.
TEST(Sweeps, TrialsMatchTrainAndEvaluateJobsAndTheBoardIsThreadIndependent) {
  TempDir dir;
  ServiceOptions o = test_options(dir.str());
  o.job_threads = 2;
  TestServer s(o);
  const std::string mg = task_dataset(s, {{"task", "mackey_glass"}, {"length", 2000}, {"seed", 2}})["id"];
  Json job = s.wait_for(s.submit(sweep_body(mg)));
  ASSERT_EQ(job["state"], "succeeded") << job.dump();
  EXPECT_EQ(job["metrics"]["trials"], 8);
  const Json result = s.get_json("/v1/jobs/" + job["id"].get<std::string>() + "/result");
  const Json& board = result["leaderboard"];
  ASSERT_EQ(board.size(), 4u);
  for (std::size_t i = 1; i < board.size(); ++i)
    EXPECT_LE(board[i - 1]["nmse"]["mean"].get<double>(), board[i]["nmse"]["mean"].get<double>());
  // the reference: each trial by hand, a train job then a free evaluate on the same rows
  for (const Json& e : board) {
    for (int seed = 0; seed < 2; ++seed) {
      Json res = {{"size", 40}, {"seed", 3 + seed}, {"feedback", true}, {"spectral_radius", e["params"]["spectral_radius"]},
                  {"leak_rate", e["params"]["leak_rate"]}};
      const Json ev = evaluate_by_hand(s, mg, train_by_hand(s, mg, res), "free");
      EXPECT_EQ(ev["nmse"].get<double>(), e["nmse_per_seed"][seed].get<double>()) << e.dump();
    }
  }
  // the best model is stored, with the point it came from
  const Json best = job["metrics"]["best"];
  EXPECT_EQ(best["params"], board[0]["params"]);
  Json meta = s.get_json("/v1/models/" + best["model"].get<std::string>())["meta"];
  EXPECT_EQ(meta["sweep"]["params"], board[0]["params"]);
  // one thread: the same board, bit for bit
  TempDir dir1;
  ServiceOptions o1 = test_options(dir1.str());
  o1.job_threads = 1;
  TestServer s1(o1);
  const std::string mg1 = task_dataset(s1, {{"task", "mackey_glass"}, {"length", 2000}, {"seed", 2}})["id"];
  EXPECT_EQ(mg1, mg);
  Json job1 = s1.wait_for(s1.submit(sweep_body(mg1)));
  ASSERT_EQ(job1["state"], "succeeded") << job1.dump();
  EXPECT_EQ(without_wall_time(s1.get_json("/v1/jobs/" + job1["id"].get<std::string>() + "/result")["leaderboard"]),
            without_wall_time(board));
  // one point per batched call: the same board
  Json one_by_one = sweep_body(mg1);
  one_by_one["batch_points"] = 1;
  Json job2 = s1.wait_for(s1.submit(one_by_one));
  ASSERT_EQ(job2["state"], "succeeded") << job2.dump();
  EXPECT_EQ(without_wall_time(s1.get_json("/v1/jobs/" + job2["id"].get<std::string>() + "/result")["leaderboard"]),
            without_wall_time(board));
}

// Two scores in one sweep, the free run over a horizon: each trial's one-step NMSE is a teacher-forced
// evaluate's on the test rows, its free-run NMSE and valid time a free evaluate's on the warm-up and
// horizon rows; a range is the list of its values; the board ranks by the first score.
TEST(Sweeps, ScoresHorizonsAndRangesMatchEvaluateJobs) {
  TempDir dir;
  TestServer s(test_options(dir.str()));
  const std::string mg = task_dataset(s, {{"task", "mackey_glass"}, {"length", 2000}, {"seed", 2}})["id"];
  Json body = sweep_body(mg);
  body.erase("mode");
  body["scores"] = {"free_run_nmse", "one_step_nmse", "free_run_valid_time"};
  body["horizon"] = 120;
  body["grid"] = {{"spectral_radius", {{"from", 0.6}, {"to", 0.95}, {"num", 2}}}, {"leak_rate", {0.5, 1.0}}};
  Json job = s.wait_for(s.submit(body));
  ASSERT_EQ(job["state"], "succeeded") << job.dump();
  EXPECT_EQ(job["metrics"]["scores"], body["scores"]);
  EXPECT_EQ(job["metrics"]["parameters"], Json({"leak_rate", "spectral_radius"}));
  const Json board = s.get_json("/v1/jobs/" + job["id"].get<std::string>() + "/result")["leaderboard"];
  ASSERT_EQ(board.size(), 4u);
  for (std::size_t i = 1; i < board.size(); ++i)
    EXPECT_LE(board[i - 1]["metrics"]["free_run_nmse"]["mean"].get<double>(), board[i]["metrics"]["free_run_nmse"]["mean"].get<double>());
  for (const Json& e : board) {
    const double sr = e["params"]["spectral_radius"].get<double>();
    EXPECT_TRUE(sr == 0.6 || sr == 0.95) << sr;
    Json res = {{"size", 40}, {"seed", 3}, {"feedback", true}, {"spectral_radius", sr}, {"leak_rate", e["params"]["leak_rate"]}};
    const std::string model = train_by_hand(s, mg, res);
    const Json tf = evaluate_by_hand(s, mg, model, "teacher_forced");
    const Json fr = evaluate_by_hand(s, mg, model, "free", 1500 + 50 + 120 + 1);
    EXPECT_EQ(tf["nmse"].get<double>(), e["metrics"]["one_step_nmse"]["per_seed"][0].get<double>()) << e.dump();
    EXPECT_EQ(fr["nmse"].get<double>(), e["metrics"]["free_run_nmse"]["per_seed"][0].get<double>()) << e.dump();
    EXPECT_EQ(fr["samples"].get<int>(), 120);
    // the task's valid time, which a free evaluate on a task dataset reports
    EXPECT_EQ(fr["task"]["valid_time"]["rows"].get<double>(),
              e["metrics"]["free_run_valid_time"]["per_seed"][0].get<double>()) << fr.dump();
    EXPECT_EQ(e["nmse"]["score"], "free_run_nmse");
  }
  // ranked by the valid time instead: highest first
  body["scores"] = {"free_run_valid_time"};
  Json job2 = s.wait_for(s.submit(body));
  ASSERT_EQ(job2["state"], "succeeded") << job2.dump();
  const Json board2 = s.get_json("/v1/jobs/" + job2["id"].get<std::string>() + "/result")["leaderboard"];
  for (std::size_t i = 1; i < board2.size(); ++i)
    EXPECT_GE(board2[i - 1]["metrics"]["free_run_valid_time"]["mean"].get<double>(),
              board2[i]["metrics"]["free_run_valid_time"]["mean"].get<double>());
  EXPECT_FALSE(board2[0].contains("nmse"));
}

// A fixed λ is a field of the space: each trial's λ is its point's, trials are batched by λ, and the
// board is the same one point at a time.
TEST(Sweeps, FixedLambdaIsSweptAndBatchedByLambda) {
  TempDir dir;
  TestServer s(test_options(dir.str()));
  const std::string mg = task_dataset(s, {{"task", "mackey_glass"}, {"length", 2000}, {"seed", 2}})["id"];
  Json body = sweep_body(mg);
  body["grid"] = {{"leak_rate", {0.5, 1.0}}, {"readout.ridge.lambda", {1e-6, 1e-3}}, {"spectral_radius", {0.7, 0.9}}};
  Json job = s.wait_for(s.submit(body));
  ASSERT_EQ(job["state"], "succeeded") << job.dump();
  const Json board = s.get_json("/v1/jobs/" + job["id"].get<std::string>() + "/result")["leaderboard"];
  ASSERT_EQ(board.size(), 8u);
  for (const Json& e : board)
    for (const Json& l : e["lambda_per_seed"]) EXPECT_EQ(l, e["params"]["readout.ridge.lambda"]) << e.dump();
  const Json& e = board[3];
  Json res = {{"size", 40}, {"seed", 3}, {"feedback", true}, {"spectral_radius", e["params"]["spectral_radius"]},
              {"leak_rate", e["params"]["leak_rate"]}};
  const Json ev = evaluate_by_hand(s, mg, train_by_hand(s, mg, res, e["params"]["readout.ridge.lambda"]), "free");
  EXPECT_EQ(ev["nmse"].get<double>(), e["nmse_per_seed"][0].get<double>()) << e.dump();
  body["batch_points"] = 1;
  Json job1 = s.wait_for(s.submit(body));
  EXPECT_EQ(without_wall_time(s.get_json("/v1/jobs/" + job1["id"].get<std::string>() + "/result")["leaderboard"]),
            without_wall_time(board));
  EXPECT_EQ(job1["metrics"]["best"]["params"], job["metrics"]["best"]["params"]);
}

// A trial whose states diverge (a linear reservoir above radius 1: non-finite Gram sums) is scored
// non-finite and ranked last with its failure stated; the other trials are what they are alone.
TEST(Sweeps, ADivergingTrialIsRankedLastNotTheEndOfTheSweep) {
  TempDir dir;
  TestServer s(test_options(dir.str()));
  const std::string mg = task_dataset(s, {{"task", "mackey_glass"}, {"length", 2000}, {"seed", 2}})["id"];
  Json body = sweep_body(mg);
  body["seeds"] = 1;
  body["grid"] = {{"activation", {"tanh", "identity"}}, {"spectral_radius", {0.9, 3.0}}};
  Json job = s.wait_for(s.submit(body));
  ASSERT_EQ(job["state"], "succeeded") << job.dump();
  const Json board = s.get_json("/v1/jobs/" + job["id"].get<std::string>() + "/result")["leaderboard"];
  ASSERT_EQ(board.size(), 4u);
  const Json& last = board[3];
  EXPECT_EQ(last["params"]["activation"], "identity");
  EXPECT_EQ(last["params"]["spectral_radius"], 3.0);
  EXPECT_TRUE(last["metrics"]["free_run_nmse"]["mean"].is_null()) << last.dump();
  ASSERT_TRUE(last.contains("failures")) << last.dump();
  EXPECT_NE(last["failures"][0]["message"].get<std::string>().find("non-finite"), std::string::npos);
  // the others: the same numbers as a sweep without the diverging point
  Json clean = body;
  clean["grid"] = {{"activation", {"tanh"}}, {"spectral_radius", {0.9, 3.0}}};
  Json job2 = s.wait_for(s.submit(clean));
  const Json board2 = s.get_json("/v1/jobs/" + job2["id"].get<std::string>() + "/result")["leaderboard"];
  for (const Json& e : board2)
    for (const Json& f : board)
      if (f["params"]["activation"] == "tanh" && f["params"]["spectral_radius"] == e["params"]["spectral_radius"])
        EXPECT_EQ(f["metrics"], e["metrics"]);
  EXPECT_FALSE(board[0].contains("failures"));
}

// The laws are fields a sweep varies by name: each trial is the train job of that law.
TEST(Sweeps, LawsAreSweptByName) {
  TempDir dir;
  TestServer s(test_options(dir.str()));
  const std::string mg = task_dataset(s, {{"task", "mackey_glass"}, {"length", 2000}, {"seed", 2}})["id"];
  Json body = sweep_body(mg);
  body["seeds"] = 1;
  body["grid"] = {{"distribution", {"uniform", "normal"}}, {"feedback_weights.kind", {"ternary", "uniform"}}};
  Json job = s.wait_for(s.submit(body));
  ASSERT_EQ(job["state"], "succeeded") << job.dump();
  const Json board = s.get_json("/v1/jobs/" + job["id"].get<std::string>() + "/result")["leaderboard"];
  ASSERT_EQ(board.size(), 4u);
  std::set<std::string> seen;
  for (const Json& e : board) {
    seen.insert(e["params"]["distribution"].get<std::string>() + "/" + e["params"]["feedback_weights.kind"].get<std::string>());
    Json res = {{"size", 40}, {"seed", 3}, {"feedback", true}, {"distribution", e["params"]["distribution"]},
                {"feedback_weights", {{"kind", e["params"]["feedback_weights.kind"]}}}};
    const Json ev = evaluate_by_hand(s, mg, train_by_hand(s, mg, res), "free");
    EXPECT_EQ(ev["nmse"].get<double>(), e["nmse_per_seed"][0].get<double>()) << e.dump();
  }
  EXPECT_EQ(seen.size(), 4u);
}

// A random search draws its points from the seed: the same request gives the same points, each in its
// range (log-uniform for a log range, one of the values for a list); another search_seed, others.
TEST(Sweeps, RandomSearchIsSeededAndInsideItsRanges) {
  TempDir dir;
  TestServer s(test_options(dir.str()));
  const std::string mg = task_dataset(s, {{"task", "mackey_glass"}, {"length", 2000}, {"seed", 2}})["id"];
  Json body = sweep_body(mg);
  body["search"] = "random";
  body["samples"] = 6;
  body["seeds"] = 1;
  body["search_seed"] = 11;
  body["grid"] = {{"spectral_radius", {{"from", 0.5}, {"to", 1.2}}},
                  {"state_noise", {{"from", 1e-6}, {"to", 1e-2}, {"log", true}}},
                  {"leak_rate", {0.3, 0.6, 1.0}}};
  auto points = [&](const Json& b) {
    Json job = s.wait_for(s.submit(b));
    EXPECT_EQ(job["state"], "succeeded") << job.dump();
    Json board = s.get_json("/v1/jobs/" + job["id"].get<std::string>() + "/result")["leaderboard"];
    std::vector<Json> p(board.size());
    for (const Json& e : board) p.at(e["point"].get<std::size_t>()) = e["params"];
    return p;
  };
  const std::vector<Json> a = points(body), a2 = points(body);
  ASSERT_EQ(a.size(), 6u);
  EXPECT_EQ(a, a2);
  int low_decades = 0;
  for (const Json& p : a) {
    const double sr = p["spectral_radius"].get<double>(), sn = p["state_noise"].get<double>(), lr = p["leak_rate"].get<double>();
    EXPECT_GE(sr, 0.5);
    EXPECT_LE(sr, 1.2);
    EXPECT_GE(sn, 1e-6);
    EXPECT_LE(sn, 1e-2);
    if (sn < 1e-4) ++low_decades;  // log-uniform: half the draws below 1e-4 on average (uniform: 1 %)
    EXPECT_TRUE(lr == 0.3 || lr == 0.6 || lr == 1.0) << lr;
  }
  EXPECT_GE(low_decades, 1);
  body["search_seed"] = 12;
  EXPECT_NE(points(body), a);
}

// Mistakes in a sweep's search space or scores are refused before it runs, naming the field.
TEST(Sweeps, ScoreAndSpaceMistakesAreRefusedNamingTheField) {
  TempDir dir;
  TestServer s(test_options(dir.str()));
  const std::string mg = task_dataset(s, {{"task", "mackey_glass"}, {"length", 2000}, {"seed", 2}})["id"];
  auto with = [&](const std::function<void(Json&)>& f) {
    Json b = sweep_body(mg);
    f(b);
    return s.post("/v1/jobs", b.dump());
  };
  expect_error(with([](Json& b) { b["grid"] = {{"input.scale", {0.5, 1}}}; }), 422, "unprocessable", "grid.input.scale");
  expect_error(with([](Json& b) {
                 b["reservoir"]["feedback"] = false;
                 b["mode"] = "teacher_forced";
                 b["grid"] = {{"feedback_weights.scale", {0.5, 1}}};
               }),
               422, "unprocessable", "grid.feedback_weights.scale");
  expect_error(with([](Json& b) {
                 b["readout"] = {{"cv", {{"lambdas", {1e-6, 1e-4}}, {"folds", 2}}}};
                 b["grid"] = {{"readout.ridge.lambda", {1e-6, 1e-4}}};
               }),
               422, "unprocessable", "grid.readout.ridge.lambda");
  expect_error(with([](Json& b) { b["grid"] = {{"readout.ridge.lambda", {1e-6, 0}}}; }), 400, "invalid_argument",
               "grid.readout.ridge.lambda[1]");
  expect_error(with([](Json& b) { b["grid"] = {{"leak_rate", {{"from", 0.1}, {"to", 1}}}}; }), 400, "invalid_argument",
               "grid.leak_rate.num");
  expect_error(with([](Json& b) { b["grid"] = {{"leak_rate", {{"from", 1}, {"to", 0.1}, {"num", 3}}}}; }), 400,
               "invalid_argument", "grid.leak_rate.to");
  expect_error(with([](Json& b) { b["grid"] = {{"state_noise", {{"from", 0}, {"to", 0.1}, {"log", true}}}}; b["search"] = "random"; b["samples"] = 2; }),
               400, "invalid_argument", "grid.state_noise.from");
  expect_error(with([](Json& b) { b["grid"] = {{"size", {40, 40.5}}}; }), 400, "invalid_argument", "grid.size[1]");
  expect_error(with([](Json& b) { b["search"] = "random"; }), 400, "invalid_argument", "samples");
  expect_error(with([](Json& b) { b["samples"] = 3; }), 400, "invalid_argument", "samples");
  expect_error(with([](Json& b) { b["search"] = "bayes"; }), 400, "invalid_argument", "search");
  expect_error(with([](Json& b) { b["scores"] = {"nmse"}; }), 400, "invalid_argument", "scores");
  expect_error(with([](Json& b) { b.erase("mode"); b["scores"] = {"one_step_nmse", "one_step_nmse"}; }), 400,
               "invalid_argument", "scores[1]");
  expect_error(with([](Json& b) { b.erase("mode"); b["scores"] = {"one_step_nmse", "bad"}; }), 400, "invalid_argument",
               "scores[1]");
  expect_error(with([](Json& b) { b["horizon"] = 400; }), 400, "invalid_argument", "horizon");
  expect_error(with([](Json& b) { b["mode"] = "teacher_forced"; b["horizon"] = 10; }), 400, "invalid_argument", "horizon");
  expect_error(with([](Json& b) { b["batch_points"] = -1; }), 400, "invalid_argument", "batch_points");
  expect_error(with([](Json& b) { b["grid"] = {{"distribution", {"uniform", "gaussian"}}}; }), 400, "invalid_argument",
               "grid.distribution[1]");
  expect_error(with([](Json& b) { b["grid"] = {{"feedback_weights.kind", {1, 2}}}; }), 400, "invalid_argument",
               "grid.feedback_weights.kind[0]");
  expect_error(with([](Json& b) { b["grid"] = {{"input.kind", {"uniform"}}}; }), 422, "unprocessable", "grid.input.kind");
  expect_error(with([](Json& b) { b["search"] = "random"; b["samples"] = 5000; }), 422, "limit_exceeded", "samples");
}

// While a sweep runs, GET /v1/jobs/{id}/partial has the leaderboard of the trials done so far; a
// finished or queued job has none (404 naming where to look).
TEST(Sweeps, PartialLeaderboardWhileItRuns) {
  TempDir dir;
  TestServer s(test_options(dir.str()));
  const std::string mg = task_dataset(s, {{"task", "mackey_glass"}, {"length", 3000}, {"seed", 2}})["id"];
  Json big = sweep_body(mg);
  big["reservoir"]["size"] = 150;
  big["end"] = 2500;
  big["test_end"] = 3000;
  big["batch_points"] = 1;
  big["grid"] = {{"spectral_radius", {0.5, 0.6, 0.7, 0.8, 0.9, 1.0}}, {"leak_rate", {0.4, 0.7, 1.0}}};
  const std::string id = s.submit(big);
  Json partial;
  for (int i = 0; i < 3000; ++i) {
    auto r = s.client->Get(("/v1/jobs/" + id + "/partial").c_str());
    ASSERT_TRUE(r);
    if (r->status == 200) {
      Json p = Json::parse(r->body);
      if (p["trials_done"].get<int>() >= 4 && p["trials_done"].get<int>() < 36) {
        partial = p;
        break;
      }
    } else {
      ASSERT_EQ(r->status, 404) << r->body;
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
  ASSERT_TRUE(partial.is_object()) << "no partial leaderboard seen while the sweep ran";
  EXPECT_EQ(partial["trials"], 36);
  EXPECT_TRUE(partial["partial"].get<bool>());
  EXPECT_EQ(partial["leaderboard"].size() * 2, partial["trials_done"].get<std::size_t>());
  Json job = s.wait_for(id, "", 120);
  ASSERT_EQ(job["state"], "succeeded") << job.dump();
  // the partial board's entries are the final board's
  const Json board = s.get_json("/v1/jobs/" + id + "/result")["leaderboard"];
  for (const Json& e : partial["leaderboard"]) {
    bool found = false;
    for (const Json& f : board)
      if (f["point"] == e["point"]) {
        found = true;
        EXPECT_EQ(f["metrics"], e["metrics"]);
      }
    EXPECT_TRUE(found) << e.dump();
  }
  expect_error(s.client->Get(("/v1/jobs/" + id + "/partial").c_str()), 404, "not_found", "id", "/result");
}

TEST(Sweeps, BadGridsAreRefusedNamingTheFieldAndASweepCanBeCancelled) {
  TempDir dir;
  TestServer s(test_options(dir.str()));
  const std::string mg = task_dataset(s, {{"task", "mackey_glass"}, {"length", 3000}, {"seed", 2}})["id"];
  auto with = [&](const char* key, const Json& v) {
    Json b = sweep_body(mg);
    b[key] = v;
    return s.post("/v1/jobs", b.dump());
  };
  expect_error(with("grid", {{"colour", {1}}}), 400, "invalid_argument", "grid.colour");
  expect_error(with("grid", {{"leak_rate", 0.5}}), 400, "invalid_argument", "grid.leak_rate");
  expect_error(with("grid", {{"spectral_radius", {0.9, -1}}}), 400, "invalid_argument", "grid.spectral_radius[1]");
  expect_error(with("grid", Json::object()), 400, "invalid_argument", "grid");
  Json many = Json::array();
  for (int i = 0; i < 50; ++i) many.push_back(0.5 + 0.01 * i);
  expect_error(with("grid", {{"spectral_radius", many}, {"leak_rate", many}}), 422, "limit_exceeded", "grid");
  expect_error(with("seeds", 0), 400, "invalid_argument", "seeds");
  expect_error(with("test_end", 5000), 400, "invalid_argument", "test_end");
  Json no_fb = sweep_body(mg);
  no_fb["reservoir"]["feedback"] = false;
  expect_error(s.post("/v1/jobs", no_fb.dump()), 422, "unprocessable", "mode");
  // cancelled while it runs: its best model is not stored
  Json big = sweep_body(mg);
  big["reservoir"]["size"] = 300;
  big["end"] = 2500;
  big["test_end"] = 3000;
  big["grid"] = {{"spectral_radius", {0.5, 0.6, 0.7, 0.8, 0.9, 1.0}}, {"leak_rate", {0.2, 0.4, 0.6, 0.8, 1.0}}};
  const std::string id = s.submit(big);
  s.wait_for(id, "running");
  s.client->Delete(("/v1/jobs/" + id).c_str());
  EXPECT_EQ(s.wait_for(id)["state"], "cancelled");
  EXPECT_EQ(s.get_json("/v1/models")["total"], 0);
}

}  // namespace
}  // namespace rcnav::server::testing

namespace rcnav::server::testing {
namespace {

// three sequences of a sine (ids 7, 7, ..., 3, ..., 9: a new one wherever the id changes), each a
// different phase: joined end to end they jump at the boundaries
std::string episodes_csv(const std::vector<int>& lengths) {
  std::ostringstream s;
  s << "ep,u,y\n";
  s.precision(17);
  const int ids[] = {7, 3, 9, 4};
  for (std::size_t e = 0; e < lengths.size(); ++e)
    for (int t = 0; t < lengths[e]; ++t) {
      const double ph = 1.3 * static_cast<double>(e);
      s << ids[e % 4] << "," << std::sin(0.07 * t + ph) << "," << std::sin(0.07 * (t + 1) + ph) << "\n";
    }
  return s.str();
}

// A table's sequence column cuts training and tests into runs: every sequence starts from the zero
// state with its own washout (training = the engine's train on those runs, built here by hand), CV
// folds take whole sequences, an evaluate of all rows predicts a sequence as an evaluate of its rows
// alone does, and a dream may not cross into the next sequence.
TEST(Datasets, SequencesAreSeparateRunsInTrainingEvaluationAndDreams) {
  TempDir dir;
  TestServer s(test_options(dir.str()));
  const std::vector<int> len = {400, 350, 450};
  auto r = upload(s, "?sequence=ep&inputs=u&outputs=y", episodes_csv(len));
  ASSERT_TRUE(r);
  ASSERT_EQ(r->status, 201) << r->body;
  const Json ds = Json::parse(r->body);
  EXPECT_EQ(ds["meta"]["sequence_starts"], Json({0, 400, 750}));
  const std::string id = ds["id"];
  const Json reservoir = {{"size", 30}, {"seed", 5}};
  for (const bool cv : {false, true}) {
    Json body = {{"kind", "train"}, {"dataset", id}, {"reservoir", reservoir}, {"washout", 20},
                 {"readout", cv ? Json{{"cv", {{"lambdas", {1e-8, 1e-4, 1e-1}}, {"folds", 3}}}} : Json{{"cv", nullptr}}}};
    Json job = s.wait_for(s.submit(body));
    ASSERT_EQ(job["state"], "succeeded") << job.dump();
    // the reference: the engine's train on one run per sequence
    const data::Table t = data::parse_table(episodes_csv(len), data::TableFormat::kCsv, {});
    const data::ChannelMatrix u = data::table_columns(t, {"u"}, 0, t.rows, "u"), y = data::table_columns(t, {"y"}, 0, t.rows, "y");
    esn::ReservoirParams p = esn::ReservoirParams::from_json(reservoir, "r");
    p.inputs = 1;
    p.outputs = 1;
    const esn::Reservoir res = esn::build_reservoir(p);
    std::vector<esn::TrainingRun> runs;
    int a = 0;
    for (std::size_t e = 0; e < len.size(); ++e) {
      esn::TrainingRun run;
      run.seq = {u.data.data(), y.data.data(), static_cast<int>(t.rows)};
      run.t_begin = a;
      run.t_end = a + len[e] - 1;
      run.washout = 20;
      run.fold = static_cast<int>(e);
      run.run_id = e;
      runs.push_back(run);
      a += len[e];
    }
    esn::TrainOptions o = esn::ReadoutOptions::from_json(body["readout"], "readout");
    const esn::TrainedReadout ref = esn::train(ExecutionContext::default_context(), {&res}, runs, o).at(0);
    EXPECT_EQ(job["metrics"]["train_nmse"].get<double>(), ref.train_nmse) << cv;
    EXPECT_EQ(job["metrics"]["lambda"].get<double>(), ref.readout.lambda) << cv;
    EXPECT_EQ(job["metrics"]["samples"].get<std::int64_t>(), 400 + 350 + 450 - 3 * (20 + 1)) << cv;
    if (!cv) continue;
    // evaluate all rows; the second sequence's predictions are an evaluate of its rows alone
    const std::string model = job["metrics"]["model"];
    Json all = s.wait_for(s.submit({{"kind", "evaluate"}, {"model", model}, {"dataset", id}, {"warmup", 10}}));
    Json one = s.wait_for(s.submit({{"kind", "evaluate"}, {"model", model}, {"dataset", id}, {"warmup", 10},
                                    {"begin", 400}, {"end", 750}}));
    ASSERT_EQ(all["state"], "succeeded") << all.dump();
    ASSERT_EQ(one["state"], "succeeded") << one.dump();
    EXPECT_EQ(all["metrics"]["sequences"], 3);
    EXPECT_EQ(one["metrics"]["sequences"], 1);
    const Json pa = s.get_json("/v1/jobs/" + all["id"].get<std::string>() + "/result")["arrays"]["predicted"]["y"];
    const Json po = s.get_json("/v1/jobs/" + one["id"].get<std::string>() + "/result")["arrays"]["predicted"]["y"];
    ASSERT_EQ(pa.size(), static_cast<std::size_t>((len[0] - 11) + (len[1] - 11) + (len[2] - 11)));
    ASSERT_EQ(po.size(), static_cast<std::size_t>(len[1] - 11));
    for (std::size_t i = 0; i < po.size(); ++i) EXPECT_EQ(pa[static_cast<std::size_t>(len[0] - 11) + i], po[i]) << i;
  }
  // mistakes: more folds than sequences, a sequence shorter than the washout, a dream across a boundary
  auto post = [&](const Json& b) { return s.post("/v1/jobs", b.dump()); };
  expect_error(post({{"kind", "train"}, {"dataset", id}, {"reservoir", reservoir}, {"washout", 20},
                     {"readout", {{"cv", {{"lambdas", {1e-8, 1e-4}}, {"folds", 4}}}}}}),
               400, "invalid_argument", "readout.cv.folds", "3 sequences");
  expect_error(post({{"kind", "train"}, {"dataset", id}, {"reservoir", reservoir}, {"washout", 360}, {"readout", {{"cv", nullptr}}}}),
               400, "invalid_argument", "washout", "sequence 1");
  Json fb = s.wait_for(s.submit({{"kind", "train"}, {"dataset", id}, {"reservoir", {{"size", 30}, {"feedback", true}}},
                                 {"inputs", Json::array()}, {"readout", {{"cv", nullptr}}}}));
  ASSERT_EQ(fb["state"], "succeeded") << fb.dump();
  expect_error(post({{"kind", "dream"}, {"model", fb["metrics"]["model"]}, {"dataset", id}, {"prefix", 300}, {"steps", 200}}),
               400, "invalid_argument", "steps", "row 400");
  Json ok = s.wait_for(s.submit({{"kind", "dream"}, {"model", fb["metrics"]["model"]}, {"dataset", id}, {"prefix", 300}, {"steps", 99}}));
  EXPECT_EQ(ok["state"], "succeeded") << ok.dump();
  // a sequence id that is not a number (the table reader refuses it first)
  expect_error(upload(s, "?sequence=ep", "ep,y\n1,2\nnan,3\n"), 400, "invalid_argument", "body", "column 'ep'");
}

}  // namespace
}  // namespace rcnav::server::testing
