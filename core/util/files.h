// Whole files written so that a reader - another process, a server polling a shared folder -
// sees either the old file or the whole new one, never a part: the bytes go to a temporary
// file beside `path` (same folder, so the rename is atomic), are flushed to disk, and the
// file is renamed into place.
#pragma once

#include <sys/types.h>

#include <string>
#include <string_view>

#include "core/util/status.h"

namespace handkin {

// kFailedPrecondition "file-write-failed" naming the path when it cannot be written.
Status WriteFileAtomically(const std::string& path, std::string_view contents, mode_t mode = 0644);

}  // namespace handkin
