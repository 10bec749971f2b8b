#include "rcnav/core/json_read.h"

#include <gtest/gtest.h>

namespace rcnav {

static std::string field_of(const std::function<void()>& f) {
  try {
    f();
  } catch (const Error& e) {
    return e.field();
  }
  return "<no error>";
}

TEST(JsonReader, ReadsTypedValuesAndRejectsUnknownKeys) {
  Json j = parse_json(R"({"size": 400, "rho": 0.9, "name": "e4", "inner": {"a": [1, 2]}})");
  JsonReader r(j, "reservoir");
  int size = 0;
  EXPECT_TRUE(r.get("size", size));
  EXPECT_EQ(size, 400);
  EXPECT_DOUBLE_EQ(r.required<double>("rho"), 0.9);
  EXPECT_EQ(r.get_or<std::string>("name", ""), "e4");
  EXPECT_EQ(r.get_or<int>("missing", 7), 7);
  auto inner = r.object("inner");
  EXPECT_EQ(inner.required<std::vector<int>>("a"), (std::vector<int>{1, 2}));
  inner.finish();
  r.finish();

  Json bad = parse_json(R"({"size": 400, "sizee": 1})");
  JsonReader r2(bad, "reservoir");
  r2.get("size", size);
  EXPECT_EQ(field_of([&] { r2.finish(); }), "reservoir.sizee");
}

TEST(JsonReader, TypeErrorsNameTheField) {
  Json j = parse_json(R"({"n": 1.5, "s": 3, "v": [1, "x"], "neg": -1})");
  JsonReader r(j, "cfg");
  EXPECT_EQ(field_of([&] { r.required<int>("n"); }), "cfg.n");
  EXPECT_EQ(field_of([&] { r.required<std::string>("s"); }), "cfg.s");
  EXPECT_EQ(field_of([&] { r.required<std::vector<double>>("v"); }), "cfg.v[1]");
  EXPECT_EQ(field_of([&] { r.required<std::uint64_t>("neg"); }), "cfg.neg");
  EXPECT_EQ(field_of([&] { r.required<int>("absent"); }), "cfg.absent");
  EXPECT_EQ(field_of([] { parse_json("{oops", "body"); }), "body");
  EXPECT_EQ(field_of([] { check_range("x", 2.0, 0.0, 1.0); }), "x");
}

}  // namespace rcnav
