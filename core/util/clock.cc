#include "core/util/clock.h"

#include <chrono>

namespace handkin {

double WallClock() {
  return std::chrono::duration<double>(std::chrono::system_clock::now().time_since_epoch()).count();
}

}  // namespace handkin
