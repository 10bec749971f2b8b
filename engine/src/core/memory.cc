// Process-wide allocator settings (see memory.h).
#include "rcnav/core/memory.h"

#include <cstdlib>
#include <cstring>

#if defined(__GLIBC__)
#include <malloc.h>
#endif

namespace rcnav {
namespace {
bool g_tuned = false;
}

bool configure_allocator() {
  const char* env = std::getenv("RCNAV_MALLOC");
  if (env != nullptr && std::strcmp(env, "default") == 0) return false;
#if defined(__GLIBC__)
  // mallopt returns 1 on success
  g_tuned = mallopt(M_MMAP_THRESHOLD, 64 << 20) == 1 && mallopt(M_TRIM_THRESHOLD, 512 << 20) == 1;
#endif
  return g_tuned;
}

const char* allocator_mode() { return g_tuned ? "tuned" : "default"; }

}  // namespace rcnav
