#include "core/util/ids.h"

#include <fmt/format.h>

#include <random>

namespace handkin {

std::string NewId() {
  thread_local std::mt19937_64 rng{std::random_device{}()};
  return fmt::format("{:016x}{:016x}", rng(), rng());
}

}  // namespace handkin
