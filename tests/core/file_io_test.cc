#include "rcnav/core/file_io.h"

#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>
#include <string>

#include "rcnav/core/error.h"

namespace rcnav {
namespace {

namespace fs = std::filesystem;

struct TempDir {
  fs::path path = fs::temp_directory_path() / ("rcnav-file-io-" + std::to_string(::getpid()));
  TempDir() { fs::create_directories(path); }
  ~TempDir() { fs::remove_all(path); }
};

TEST(FileIo, WritesAndReadsBackEveryByte) {
  TempDir d;
  std::string bytes(200000, '\0');
  for (std::size_t i = 0; i < bytes.size(); ++i) bytes[i] = static_cast<char>((i * 131) % 256);
  const std::string p = (d.path / "a.bin").string();
  write_file(p, bytes, "--out");
  EXPECT_EQ(read_file(p, "--in"), bytes);  // more than one 64 KiB read, zero bytes included
  write_file(p, "", "--out");               // truncated
  EXPECT_EQ(read_file(p, "--in"), "");
}

TEST(FileIo, ErrorsNameTheFieldAndThePath) {
  TempDir d;
  const std::string missing = (d.path / "missing.json").string();
  try {
    read_file(missing, "CONFIG");
    ADD_FAILURE();
  } catch (const Error& e) {
    EXPECT_EQ(e.field(), "CONFIG");
    EXPECT_EQ(e.code(), ErrorCode::kNotFound);
    EXPECT_NE(e.message().find(missing), std::string::npos) << e.message();
  }
  // a folder opens as a file but cannot be read: an error, not an empty or cut result
  try {
    read_file(d.path.string(), "MODEL");
    ADD_FAILURE();
  } catch (const Error& e) {
    EXPECT_EQ(e.field(), "MODEL");
    EXPECT_NE(e.message().find("cannot"), std::string::npos) << e.message();
  }
  try {
    write_file((d.path / "no" / "x.json").string(), "{}", "--out");
    ADD_FAILURE();
  } catch (const Error& e) {
    EXPECT_EQ(e.field(), "--out");
    EXPECT_EQ(e.code(), ErrorCode::kIo);
    EXPECT_NE(e.message().find("for writing"), std::string::npos) << e.message();
  }
  // the field may be the path itself: the message does not repeat it
  try {
    read_file(missing, missing);
    ADD_FAILURE();
  } catch (const Error& e) {
    EXPECT_EQ(e.message(), "cannot open file");
  }
}

}  // namespace
}  // namespace rcnav
