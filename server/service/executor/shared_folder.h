// The files of the shared folder (--shared-dir), which every node of a cluster sees and which
// other users of the cluster may be able to write into. A job's folder is made private to the
// server's account (0700, refused if somebody else made it first); what the server reads back
// from it is read only if it is a regular file of the server's own account, never through a
// symbolic link, never blocking on a FIFO, never more than a bound.
#pragma once

#include <cstdint>
#include <string>

#include "core/util/status.h"

namespace handkin {

// Whether `path` is a folder (not a link) of this account that nobody else may write.
bool IsPrivateFolder(const std::string& path);

// Makes `path` (mode 0700), or accepts it if it exists already as a private folder (one of an
// earlier attempt). kFailedPrecondition "shared-dir-unusable" otherwise.
Status MakePrivateFolder(const std::string& path);

// The file whole, at most `limit` bytes. kNotFound "file-missing" when there is none;
// kDataLoss "file-untrusted" when it is not a regular file of this account or larger.
StatusOr<std::string> ReadOwnFile(const std::string& path, int64_t limit);

// The last `bytes` of the file (same rules as ReadOwnFile, any size), with control
// characters but newlines replaced by spaces; empty when it cannot be read.
std::string TailOfOwnFile(const std::string& path, int64_t bytes);

// Whether a regular file (not a link) is at `path`.
bool IsRegularFile(const std::string& path);

}  // namespace handkin
