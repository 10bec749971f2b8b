// data_dir(): the environment variable, else the source-tree folder when it exists, else the
// installed folder.
#include "rcnav/core/data_dir.h"

#include <gtest/gtest.h>

#include <cstdlib>
#include <filesystem>

namespace rcnav {
namespace {

constexpr const char* kVar = "RCNAV_DATA_DIR_TEST";

TEST(DataDir, SourceFolderWhenItExistsElseInstalled) {
  unsetenv(kVar);
  const std::string here = std::filesystem::temp_directory_path().string();
  EXPECT_EQ(data_dir(kVar, here.c_str(), "/installed/share/rcnav/x"), here);
  EXPECT_EQ(data_dir(kVar, "/no/such/source/folder", "/installed/share/rcnav/x"), "/installed/share/rcnav/x");
}

TEST(DataDir, EnvironmentVariableFirstUnlessEmpty) {
  const std::string here = std::filesystem::temp_directory_path().string();
  setenv(kVar, "/from/the/variable", 1);
  EXPECT_EQ(data_dir(kVar, here.c_str(), "/installed"), "/from/the/variable");
  setenv(kVar, "", 1);
  EXPECT_EQ(data_dir(kVar, here.c_str(), "/installed"), here);
  unsetenv(kVar);
}

}  // namespace
}  // namespace rcnav
