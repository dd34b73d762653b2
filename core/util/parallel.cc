#include "core/util/parallel.h"

#include "core/util/progress.h"

namespace handkin {

ParallelFor& Serial() {
  static SerialFor serial;
  return serial;
}

namespace {
class NullProgress final : public Progress {
 public:
  void Update(int64_t, int64_t, std::string_view) override {}
};
}  // namespace

Progress& NoProgress() {
  static NullProgress none;
  return none;
}

}  // namespace handkin
