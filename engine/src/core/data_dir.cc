// Where a bundled data folder is found at run time (see data_dir.h).
#include "rcnav/core/data_dir.h"

#include <cstdlib>
#include <filesystem>
#include <system_error>

namespace rcnav {

std::string data_dir(const char* env_var, const char* source_dir, const char* install_dir) {
  if (const char* e = std::getenv(env_var); e != nullptr && *e != '\0') return e;
  std::error_code ec;
  if (std::filesystem::is_directory(source_dir, ec)) return source_dir;
  return install_dir;
}

}  // namespace rcnav
