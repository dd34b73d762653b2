// Text from outside (file headers, URLs, form fields) is bytes, not UTF-8. Everything that
// goes into a JSON document or a problem detail passes through ValidUtf8 first, so that no
// encoder can throw on it and no client receives invalid text.
#pragma once

#include <string>
#include <string_view>

namespace handkin {

// True when `text` is well-formed UTF-8 (RFC 3629: no overlong forms, no surrogates, nothing
// above U+10FFFF).
bool IsValidUtf8(std::string_view text);

// `text` with every ill-formed byte sequence replaced by U+FFFD (the replacement character);
// valid text is returned unchanged.
std::string ValidUtf8(std::string_view text);

}  // namespace handkin
