// Identifiers for what the service creates (hands, jobs, models, temporary files).
#pragma once

#include <string>

namespace handkin {

// A fresh random identifier: 128 bits as 32 lower-case hex digits.
std::string NewId();

}  // namespace handkin
