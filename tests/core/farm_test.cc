// The one-process farm and the journal of finished units (rcnav/core/farm.h): hand-out order,
// side-by-side runs, a resumed run taking the journal's units, a cut last line, a foreign header.
#include "rcnav/core/farm.h"

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>

#include "rcnav/core/error.h"

namespace rcnav {
namespace {

std::vector<FarmUnit> five() { return {{"a", 1}, {"b", 5}, {"c", 3}, {"d", 5}, {"e", 0}}; }

TEST(Farm, HandsOutLargestCostFirstTiesToTheLowerIndexAndSkips) {
  EXPECT_EQ(handout_order(five(), {}), (std::vector<std::size_t>{1, 3, 2, 0, 4}));
  EXPECT_EQ(handout_order(five(), {false, true, false, false, true}), (std::vector<std::size_t>{3, 2, 0}));
}

TEST(Farm, SideBySideComputesEveryUnitOnce) {
  ExecutionContext ctx(2);
  Farm f;
  f.side_by_side = &ctx;
  std::vector<int> seen(5, 0);
  run_units(f, nullptr, five(), [](std::size_t i) { return Json(static_cast<int>(i * i)); },
            [&](std::size_t i, Json r, const UnitRecord& from) {
              EXPECT_EQ(r.get<int>(), static_cast<int>(i * i));
              EXPECT_EQ(from.rank, 0);
              ++seen[i];
            });
  EXPECT_EQ(seen, (std::vector<int>{1, 1, 1, 1, 1}));
  EXPECT_EQ(f.records().size(), 5u);
}

TEST(Farm, AResumedRunTakesTheJournalsUnitsAndDropsACutLine) {
  const std::string path = (std::filesystem::temp_directory_path() / "rcnav_farm_journal.jsonl").string();
  const Json head = {{"kind", "test"}, {"n", 5}};
  {
    UnitJournal j(path, head, false);
    Farm f;
    int computed = 0;
    // the first run stops (throws) at its third unit: units 1 and 3 are in the journal
    EXPECT_THROW(run_units(f, &j, five(),
                           [&](std::size_t i) -> Json {
                             if (++computed == 3) throw Error("unit", "stopped");
                             return Json{{"v", static_cast<int>(i) * 10}};
                           },
                           [](std::size_t, Json, const UnitRecord&) {}),
                 Error);
  }
  {  // a killed process's half-written line
    std::ofstream out(path, std::ios::app);
    out << "{\"unit\":2,\"rank\":0,\"res";
  }
  UnitJournal j(path, head, true);
  EXPECT_EQ(j.finished().size(), 2u);
  Farm f;
  std::vector<std::size_t> computed;
  std::map<std::size_t, int> got;
  run_units(f, &j, five(),
            [&](std::size_t i) {
              computed.push_back(i);
              return Json{{"v", static_cast<int>(i) * 10}};
            },
            [&](std::size_t i, Json r, const UnitRecord&) { got[i] = r["v"].get<int>(); });
  EXPECT_EQ(computed, (std::vector<std::size_t>{2, 0, 4}));
  EXPECT_EQ(got, (std::map<std::size_t, int>{{0, 0}, {1, 10}, {2, 20}, {3, 30}, {4, 40}}));
  EXPECT_EQ(f.records()[0].rank, -1);  // taken from the journal
  // the journal is whole again: a third open reads all five
  EXPECT_EQ(UnitJournal(path, head, true).finished().size(), 5u);
  EXPECT_EQ(UnitJournal::header_of(path), head);
  // another run's header is refused, naming --resume
  try {
    UnitJournal other(path, Json{{"kind", "test"}, {"n", 6}}, true);
    FAIL() << "a foreign journal was taken";
  } catch (const Error& e) {
    EXPECT_EQ(e.field(), "--resume");
    EXPECT_NE(e.message().find("written by another run"), std::string::npos);
  }
  std::filesystem::remove(path);
}

}  // namespace
}  // namespace rcnav
