// rcnav/core/text.h — text from outside (a client's path, id, query value, a file's bytes) made
// safe to put into a message, a JSON answer or a log line.
#pragma once

#include <cstddef>
#include <string>
#include <string_view>

namespace rcnav {

// `s` as valid UTF-8 of at most `max_bytes` bytes (plus "..." when cut): every byte that is not
// part of a well-formed UTF-8 sequence becomes U+FFFD, control characters (below 0x20 and 0x7f)
// become "\xNN", so the result can be serialised as JSON and printed on one log line.
std::string printable(std::string_view s, std::size_t max_bytes = 200);

// True when `s` is well-formed UTF-8 (no overlong forms, surrogates or code points > U+10FFFF).
bool is_valid_utf8(std::string_view s);

}  // namespace rcnav
