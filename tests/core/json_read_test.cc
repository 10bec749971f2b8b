#include "rcnav/core/json_read.h"

#include <gtest/gtest.h>

#include "rcnav/core/text.h"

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

// What a client can put in a body: each is an Error naming a field, never another exception.
TEST(ParseJson, HostileTextIsAnErrorNamingTheField) {
  // numbers no double holds (nlohmann throws out_of_range for them, not parse_error)
  EXPECT_EQ(field_of([] { parse_json(R"({"steps": 1e400})", "body"); }), "body");
  EXPECT_EQ(field_of([] { parse_json(R"({"steps": -1e400})", "body"); }), "body");
  // invalid UTF-8 in a string and in a key; the message itself is valid UTF-8
  for (const char* text : {"{\"a\": \"\xff\"}", "{\"\xc3\x28\": 1}", "\xed\xa0\x80"}) {
    try {
      parse_json(text, "body");
      ADD_FAILURE() << "accepted invalid UTF-8";
    } catch (const Error& e) {
      EXPECT_EQ(e.field(), "body");
      EXPECT_TRUE(is_valid_utf8(e.message())) << e.message();
    }
  }
}

TEST(ParseJson, DuplicateKeysAreRefusedWithTheirPath) {
  EXPECT_EQ(field_of([] { parse_json(R"({"kind": "a", "kind": "b"})", "body"); }), "kind");
  EXPECT_EQ(field_of([] { parse_json(R"({"config": {"reservoir": {"size": 1, "size": 2}}})", "body"); }),
            "config.reservoir.size");
  EXPECT_EQ(field_of([] { parse_json(R"({"walls": [{"x0": 1}, {"x0": 2, "y0": 1, "x0": 3}]})", "f"); }),
            "walls[1].x0");
  EXPECT_EQ(field_of([] { parse_json(R"([[1, 2], {"a": [3, {"b": 1, "b": 2}]}])", "f"); }), "[1].a[1].b");
  // the same key in sibling objects, and after a nested object, is fine
  Json ok = parse_json(R"({"a": {"x": 1}, "b": {"x": 2}, "c": [{"x": 1}, {"x": 2}], "x": 3})");
  EXPECT_EQ(ok["x"], 3);
  EXPECT_EQ(ok["c"][1]["x"], 2);
}

TEST(JsonReader, IntegersAtTheEdgesOfTheirTypes) {
  // 2^64 is parsed as a double that equals (double) UINT64_MAX: it must not wrap to 0
  Json j = parse_json(R"({"max": 18446744073709551615, "over": 18446744073709551616, "i63": 9223372036854775808,
                          "big": 2e19, "neg": -1})");
  JsonReader r(j, "");
  EXPECT_EQ(r.required<std::uint64_t>("max"), 18446744073709551615ULL);
  EXPECT_EQ(field_of([&] { r.required<std::uint64_t>("over"); }), "over");
  EXPECT_EQ(field_of([&] { r.required<std::int64_t>("i63"); }), "i63");
  EXPECT_EQ(r.required<std::uint64_t>("i63"), 9223372036854775808ULL);
  EXPECT_EQ(field_of([&] { r.required<std::uint64_t>("big"); }), "big");
  EXPECT_EQ(field_of([&] { r.required<std::uint64_t>("neg"); }), "neg");
  EXPECT_EQ(field_of([&] { r.required<int>("max"); }), "max");
}

TEST(JsonReader, NullIsRefusedNotTakenForTheDefault) {
  Json j = parse_json(R"({"steps": null})");
  JsonReader r(j, "job");
  int steps = 20000;
  EXPECT_EQ(field_of([&] { r.get("steps", steps); }), "job.steps");
  EXPECT_TRUE(r.is_null("steps"));
  EXPECT_FALSE(r.has("steps"));
  EXPECT_EQ(r.find("steps"), nullptr);  // raw access still sees null as absent
}

// printable() against a byte-by-byte reference of the cases it must handle
TEST(Text, PrintableIsValidUtf8OnOneLine) {
  EXPECT_EQ(printable("plain /v1/jobs"), "plain /v1/jobs");
  EXPECT_EQ(printable("x\xffy"), "x\xef\xbf\xbdy");             // a stray byte -> U+FFFD
  EXPECT_EQ(printable("\xc3\xa9t\xc3\xa9"), "\xc3\xa9t\xc3\xa9");   // é kept
  EXPECT_EQ(printable("\xc0\x80"), "\xef\xbf\xbd\xef\xbf\xbd");       // overlong NUL
  EXPECT_EQ(printable("\xed\xa0\x80"), "\xef\xbf\xbd\xef\xbf\xbd\xef\xbf\xbd");  // a surrogate
  EXPECT_EQ(printable("\xf4\x90\x80\x80").substr(0, 3), "\xef\xbf\xbd");  // above U+10FFFF
  EXPECT_EQ(printable("a\nb\x7f"), "a\\x0ab\\x7f");
  EXPECT_EQ(printable(std::string("a\0b", 3)), "a\\x00b");
  EXPECT_EQ(printable(std::string(300, 'z'), 10), std::string(10, 'z') + "...");
  EXPECT_EQ(printable("\xc3\xa9\xc3\xa9", 3), "\xc3\xa9...");  // never cut inside a character
  EXPECT_TRUE(is_valid_utf8("\xf0\x9f\x98\x80"));
  EXPECT_FALSE(is_valid_utf8("\xf0\x9f\x98"));
  // dump_json never throws, whatever a string holds
  Json j = {{"id", std::string("job_\xff")}};
  EXPECT_EQ(dump_json(j), "{\"id\":\"job_\xef\xbf\xbd\"}");
}

}  // namespace rcnav
