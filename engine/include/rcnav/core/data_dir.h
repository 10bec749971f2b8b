// rcnav/core/data_dir.h — where a bundled data folder is found at run time.
//
// The bundled environments (simulator/environments), experiment presets (experiments/) and web
// page (web/) are read from folders whose paths the build bakes in twice: the source tree's
// folder (a build tree) and the folder `cmake --install` copies it to
// (<prefix>/share/rcnav/...). data_dir() picks, in order: the environment variable `env_var`
// when it is set and not empty (an installed package moved to another prefix, or a user's own
// folder); the source-tree folder when it exists; the installed folder otherwise.
#pragma once

#include <string>

namespace rcnav {

std::string data_dir(const char* env_var, const char* source_dir, const char* install_dir);

}  // namespace rcnav
