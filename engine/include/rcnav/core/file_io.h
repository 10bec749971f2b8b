// rcnav/core/file_io.h — whole files in and out, with errors that name what the user gave.
//
// `field` is what an error names: a command-line flag ("--out", "CONFIG"), a request field, or the
// path itself. Messages name the path too (unless the field already is the path).
#pragma once

#include <string>
#include <string_view>

namespace rcnav {

// The whole file. Error(kNotFound, field, "cannot open PATH") when it cannot be opened,
// Error(kIo, field, "cannot read PATH") when reading fails.
std::string read_file(const std::string& path, const std::string& field);

// Writes `bytes` to `path` (created or truncated). Error(kIo, field, "cannot open PATH for
// writing"), or throw_write_error's (kStorageFull when the disk is full).
void write_file(const std::string& path, std::string_view bytes, const std::string& field);

}  // namespace rcnav
