// User datasets as tables (rcnav/data/table.h): CSV, .npy and .npz bytes against hand-written
// expectations and files NumPy wrote; every malformed input an rcnav::Error naming where.
#include <unistd.h>

#include <gtest/gtest.h>

#include <cstdio>
#include <filesystem>
#include <map>
#include <string>
#include <vector>

#include "rcnav/core/error.h"
#include "rcnav/core/npy.h"
#include "rcnav/data/table.h"

namespace rcnav::data {
namespace {

std::string from_hex(const std::string& h) {
  std::string out;
  for (std::size_t i = 0; i + 1 < h.size(); i += 2) out.push_back(static_cast<char>(std::stoi(h.substr(i, 2), nullptr, 16)));
  return out;
}

// the message of the Error parse_table throws (empty when it does not throw)
std::string error_of(const std::string& bytes, TableFormat f, ErrorCode* code = nullptr, TableReadOptions o = {}) {
  try {
    parse_table(bytes, f, o);
  } catch (const Error& e) {
    if (code) *code = e.code();
    return e.message();
  }
  return "";
}

TEST(Table, CsvWithHeaderSpacesCrlfBomAndBlankLines) {
  const std::string csv = "\xEF\xBB\xBF" "t, \"u\" ,y\r\n0, 0.5, -1e-3\r\n\n1,-2.25,  4\r\n";
  Table t = parse_table(csv, TableFormat::kCsv);
  ASSERT_EQ(t.columns, (std::vector<std::string>{"t", "u", "y"}));
  ASSERT_EQ(t.rows, 2u);
  EXPECT_EQ(t.values, (std::vector<double>{0, 0.5, -1e-3, 1, -2.25, 4}));
  EXPECT_EQ(t.source, "csv");
  EXPECT_EQ(t.find("y"), 2);
  EXPECT_EQ(t.find("z"), -1);
  EXPECT_EQ(sniff_table_format(csv), TableFormat::kCsv);
}

TEST(Table, CsvErrorsNameTheLineTheColumnAndTheByte) {
  // "a,b\n" is 4 bytes, so line 2 starts at byte 4 and its second value at byte 6
  EXPECT_EQ(error_of("a,b\n1,x\n", TableFormat::kCsv), "line 2 (byte 4), column 'b' (byte 6): 'x' is not a number");
  EXPECT_EQ(error_of("a,b\n1,2\n3\n", TableFormat::kCsv), "line 3 (byte 8) has 1 values, the header 2 columns");
  EXPECT_EQ(error_of("a,b\n1,\n", TableFormat::kCsv), "line 2 (byte 4), column 'b' (byte 6) is empty");
  EXPECT_EQ(error_of("a,b\n1,nan\n", TableFormat::kCsv), "line 2 (byte 4), column 'b' (byte 6): nan is not finite");
  EXPECT_EQ(error_of("a,b\n1,1e999\n", TableFormat::kCsv), "line 2 (byte 4), column 'b' (byte 6): 1e999 is out of range");
  EXPECT_NE(error_of("1,2\n3,4\n", TableFormat::kCsv).find("must be a header"), std::string::npos);
  EXPECT_NE(error_of("a,a\n1,2\n", TableFormat::kCsv).find("appears twice"), std::string::npos);
  EXPECT_NE(error_of("a,\n1,2\n", TableFormat::kCsv).find("has no name"), std::string::npos);
  EXPECT_NE(error_of("a,\x01\n1,2\n", TableFormat::kCsv).find("not printable"), std::string::npos);
  EXPECT_NE(error_of("", TableFormat::kCsv).find("empty"), std::string::npos);
  EXPECT_NE(error_of("a,b\n", TableFormat::kCsv).find("no rows"), std::string::npos);
  ErrorCode code{};
  TableReadOptions small;
  small.max_rows = 2;
  EXPECT_NE(error_of("a\n1\n2\n3\n", TableFormat::kCsv, &code, small).find("over the limit of 2"), std::string::npos);
  EXPECT_EQ(code, ErrorCode::kLimit);
}

// a .npy written byte by byte: float32, shape (3, 2), C order, then the same values in Fortran order
std::string npy_f4(bool fortran) {
  std::string header = std::string("{'descr': '<f4', 'fortran_order': ") + (fortran ? "True" : "False") + ", 'shape': (3, 2), }";
  while ((10 + header.size() + 1) % 64 != 0) header += ' ';
  header += '\n';
  std::string b = std::string("\x93NUMPY\x01\x00", 8);
  b.push_back(static_cast<char>(header.size() & 0xff));
  b.push_back(static_cast<char>(header.size() >> 8));
  b += header;
  const float c_order[] = {1, 2, 3, 4, 5, 6.5f};           // rows (1, 2), (3, 4), (5, 6.5)
  const float f_order[] = {1, 3, 5, 2, 4, 6.5f};           // the same matrix column by column
  b.append(reinterpret_cast<const char*>(fortran ? f_order : c_order), sizeof c_order);
  return b;
}

TEST(Table, NpyTwoDimensionalInBothOrdersAndOneDimensional) {
  for (bool fortran : {false, true}) {
    Table t = parse_table(npy_f4(fortran), TableFormat::kNpy);
    EXPECT_EQ(t.columns, (std::vector<std::string>{"c0", "c1"}));
    EXPECT_EQ(t.values, (std::vector<double>{1, 2, 3, 4, 5, 6.5}));
  }
  TableReadOptions named;
  named.columns = {"u", "y"};
  EXPECT_EQ(parse_table(npy_f4(false), TableFormat::kNpy, named).columns, named.columns);
  named.columns = {"u"};
  EXPECT_NE(error_of(npy_f4(false), TableFormat::kNpy, nullptr, named).find("1 names for the 2 columns"), std::string::npos);
  const double v[] = {0.25, -3};
  Table one = parse_table(npy_bytes(NpyArray::from(v, {2})), TableFormat::kNpy);
  EXPECT_EQ(one.columns, (std::vector<std::string>{"value"}));
  EXPECT_EQ(one.values, (std::vector<double>{0.25, -3}));
  EXPECT_EQ(sniff_table_format(npy_f4(false)), TableFormat::kNpy);
}

TEST(Table, MalformedNpyIsAnErrorNotACrash) {
  std::string b = npy_f4(false);
  // a shape whose byte count overflows, a non-numeric shape, a cut file, a non-finite value
  std::string big = b;
  big.replace(big.find("(3, 2)"), 6, "(99999999999999999, 999999)");
  EXPECT_NE(error_of(big, TableFormat::kNpy).find("npy"), std::string::npos);
  std::string bad = b;
  bad.replace(bad.find("(3, 2)"), 6, "(3, x)");
  EXPECT_NE(error_of(bad, TableFormat::kNpy).find("malformed npy shape"), std::string::npos);
  EXPECT_NE(error_of(b.substr(0, b.size() - 3), TableFormat::kNpy).find("truncated"), std::string::npos);
  const double inf[] = {1, 1.0 / 0.0};
  EXPECT_NE(error_of(npy_bytes(NpyArray::from(inf, {2})), TableFormat::kNpy).find("row 1, column 0 is not finite"), std::string::npos);
  const double cube[] = {1, 2, 3, 4, 5, 6, 7, 8};
  EXPECT_NE(error_of(npy_bytes(NpyArray::from(cube, {2, 2, 2})), TableFormat::kNpy).find("3 dimensions"), std::string::npos);
}

// written by NumPy: np.savez_compressed(f, u=np.array([0.5, -1.25, 2.0]), y=np.array([[1, 2], [3, 4], [5, 6]], dtype=np.int32))
const char* kNumpyNpz = "504b03041400000008000000210092378ff2500000009800000005001400752e6e707901001000980000000000000050000000000000009bec17ea1b10c9c850c650ad9e925a9c5ca46ea5a06e9366a1aea3a09e965f54529498179f5f94920a12774bcc294e058a17672416a402f91ac63a9a3a0ab50a14002e063078600fa1bfec87d00c0e00504b0304140000000800000021005068b239570000009800000005001400792e6e707901001000980000000000000057000000000000009bec17ea1b10c9c850c650ad9e925a9c5ca46ea5a06e9369a2aea3a09e965f54529498179f5f94920a12774bcc294e058a17672416a402f91ac63a0a469a3a0ab50a64032e460606062620660662162066056236200600504b010214031400000008000000210092378ff25000000098000000050000000000000000000000800100000000752e6e7079504b01021403140000000800000021005068b2395700000098000000050000000000000000000000800187000000792e6e7079504b0506000000000200020066000000150100000000";

TEST(Table, NpzFromNumpyDeflatedMembersBecomeNamedColumns) {
  const std::string z = from_hex(kNumpyNpz);
  EXPECT_EQ(sniff_table_format(z), TableFormat::kNpz);
  Table t = parse_table(z, TableFormat::kNpz);
  EXPECT_EQ(t.columns, (std::vector<std::string>{"u", "y_0", "y_1"}));
  ASSERT_EQ(t.rows, 3u);
  EXPECT_EQ(t.values, (std::vector<double>{0.5, 1, 2, -1.25, 3, 4, 2.0, 5, 6}));
  // cut anywhere, it is an error, never a crash
  for (std::size_t n = 0; n < z.size(); n += 7) EXPECT_NE(error_of(z.substr(0, n), TableFormat::kNpz), "") << n;
}

// the bytes of an .npz written by write_npz
std::string npz_bytes(const std::map<std::string, NpyArray>& arrays) {
  const std::string path = (std::filesystem::temp_directory_path() / ("rcnav_table_test_" + std::to_string(::getpid()) + ".npz")).string();  // ctest runs tests side by side
  write_npz(path, arrays);
  std::FILE* f = std::fopen(path.c_str(), "rb");
  std::string z;
  for (int c; (c = std::fgetc(f)) != EOF;) z.push_back(static_cast<char>(c));
  std::fclose(f);
  std::filesystem::remove(path);
  return z;
}

TEST(Table, NpzMembersOfDifferentLengthsAreRefusedNamingTheMember) {
  const double a[] = {1, 2, 3}, b[] = {1, 2};
  EXPECT_EQ(error_of(npz_bytes({{"a", NpyArray::from(a, {3})}, {"b", NpyArray::from(b, {2})}}), TableFormat::kNpz),
            "member 'b' has 2 rows, the arrays before it 3");
}

// what a hostile file may claim: the caps hold before anything is built from the claim
TEST(Table, ShapesAndWidthsAreCheckedBeforeAnythingIsBuilt) {
  // a zero-row array of 1e18 columns (0 bytes of data): refused, no name made
  std::string h = "{'descr': '|u1', 'fortran_order': False, 'shape': (0, 1000000000000000000), }";
  while ((10 + h.size() + 1) % 64 != 0) h += ' ';
  h += '\n';
  std::string b = std::string("\x93NUMPY\x01\x00", 8);
  b.push_back(static_cast<char>(h.size() & 0xff));
  b.push_back(static_cast<char>(h.size() >> 8));
  b += h;
  EXPECT_NE(error_of(b, TableFormat::kNpy).find("no rows"), std::string::npos);
  // one row, more columns than the cap: kLimit before the names
  TableReadOptions cap;
  cap.max_columns = 10;
  std::vector<std::uint8_t> wide(11, 1);
  ErrorCode code{};
  EXPECT_NE(error_of(npy_bytes(NpyArray::from(wide.data(), {1, 11})), TableFormat::kNpy, &code, cap).find("11 columns"),
            std::string::npos);
  EXPECT_EQ(code, ErrorCode::kLimit);
  // a CSV header wider than the cap, a row wider than the header: refused while splitting
  EXPECT_NE(error_of(std::string(20, 'a') + ",b,c,d,e,f,g,h,i,j,k,l\n1\n", TableFormat::kCsv, &code, cap).find("more than 10 columns"),
            std::string::npos);
  EXPECT_EQ(code, ErrorCode::kLimit);
  EXPECT_EQ(error_of("a,b\n1,2,3,4,5,6\n", TableFormat::kCsv), "line 2 (byte 4) has more values than the header 2 columns");
}

TEST(Table, NpzMemberOverTheValueCapIsRefusedBeforeItIsUnpacked) {
  std::vector<double> v(10000, 1.0);
  const std::string z = npz_bytes({{"a", NpyArray::from(v.data(), {v.size()})}});
  ErrorCode code{};
  TableReadOptions cap;
  cap.max_values = 100;  // 800 bytes of values (plus the header's room) per member
  EXPECT_NE(error_of(z, TableFormat::kNpz, &code, cap).find("unpacks to 80128 bytes"), std::string::npos);
  EXPECT_EQ(code, ErrorCode::kLimit);
  EXPECT_EQ(parse_table(z, TableFormat::kNpz).rows, 10000u);
  // the same member listed twice in the central directory (a few bytes that would unpack it
  // again and again): refused
  std::string twice = z;
  std::size_t eocd = twice.rfind(std::string("PK\x05\x06", 4));
  ASSERT_NE(eocd, std::string::npos);
  auto get = [&](std::size_t p, int n) {
    std::uint32_t v = 0;
    for (int i = 0; i < n; ++i) v |= static_cast<std::uint32_t>(static_cast<unsigned char>(twice[p + i])) << (8 * i);
    return v;
  };
  auto put = [&](std::size_t p, int n, std::uint32_t v) {
    for (int i = 0; i < n; ++i) twice[p + i] = static_cast<char>((v >> (8 * i)) & 0xff);
  };
  const std::uint32_t cd = get(eocd + 16, 4), cd_size = get(eocd + 12, 4);
  const std::string entry = twice.substr(cd, cd_size);  // one member: its one entry
  twice.insert(cd + cd_size, entry);
  eocd += entry.size();
  put(eocd + 8, 2, 2);
  put(eocd + 10, 2, 2);
  put(eocd + 12, 4, cd_size * 2);
  EXPECT_NE(error_of(twice, TableFormat::kNpz).find("two ZIP entries share"), std::string::npos);
  // members each under the value cap, together over it: refused once their shapes are known,
  // before the table is filled
  std::vector<double> part(60, 1.0);
  std::map<std::string, NpyArray> many;
  for (int i = 0; i < 3; ++i) many["m" + std::to_string(i)] = NpyArray::from(part.data(), {part.size()});
  TableReadOptions cap2;
  cap2.max_values = 100;
  EXPECT_EQ(error_of(npz_bytes(many), TableFormat::kNpz, &code, cap2), "60 x 2 values, over the limit of 100");
  EXPECT_EQ(code, ErrorCode::kLimit);
  cap2.max_values = 180;
  EXPECT_EQ(parse_table(npz_bytes(many), TableFormat::kNpz, cap2).cols(), 3u);
}

TEST(Table, StoredFormRoundTripsAndSelectsColumns) {
  Table t = parse_table("t,u,y\n0,0.5,1\n1,0.25,2\n2,0.125,3\n", TableFormat::kCsv);
  const std::string path = (std::filesystem::temp_directory_path() / ("rcnav_table_test_store_" + std::to_string(::getpid()) + ".npz")).string();
  write_table(t, path);
  EXPECT_TRUE(is_table_file(path));
  Table r = read_table(path);
  EXPECT_EQ(r.columns, t.columns);
  EXPECT_EQ(r.values, t.values);
  EXPECT_EQ(r.source, "csv");
  std::map<std::string, NpyArray> z = read_npz(path);  // what numpy sees
  EXPECT_EQ(z.at("values").shape, (std::vector<std::size_t>{3, 3}));
  std::filesystem::remove(path);
  ChannelMatrix m = table_columns(t, {"y", "u"}, 1, 3, "outputs");
  EXPECT_EQ(m.rows, 2u);
  EXPECT_EQ(m.data, (std::vector<double>{2, 0.25, 3, 0.125}));
  try {
    table_columns(t, {"u", "v"}, 0, 3, "inputs");
    FAIL() << "no error";
  } catch (const Error& e) {
    EXPECT_EQ(e.field(), "inputs[1]");
    EXPECT_EQ(e.message(), "the dataset has no column 'v' (its columns: t, u, y)");
  }
}

}  // namespace
}  // namespace rcnav::data
