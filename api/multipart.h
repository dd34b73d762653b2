// multipart/form-data (RFC 7578), for the web form's uploads: the body, already streamed to a
// file, is split into its parts without reading it into memory (the file is mapped), each
// file part copied to its own file.
#pragma once

#include <cstddef>
#include <map>
#include <string>
#include <vector>

#include "core/util/status.h"

namespace handkin::api {

// The longest text field a form may hold.
inline constexpr size_t kMaxFormFieldBytes = 64 * 1024;

struct FormPart {
  std::string name;      // the form field
  std::string filename;  // empty for text fields
  std::string value;     // text fields (up to kMaxFormFieldBytes)
  std::string path;      // file fields: where the part's bytes were written
  int64_t size = 0;
};

// The boundary of a "multipart/form-data; boundary=..." content type; kInvalidArgument
// "multipart-invalid" when there is none.
StatusOr<std::string> MultipartBoundary(const std::string& content_type);

// Splits `body_file`; file parts are written to `out_dir` (random names). The caller removes
// them. kInvalidArgument "multipart-invalid" for a malformed body.
StatusOr<std::vector<FormPart>> SplitMultipart(const std::string& body_file,
                                               const std::string& boundary,
                                               const std::string& out_dir);

}  // namespace handkin::api
