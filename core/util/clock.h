// Time as the service records it: Unix seconds as a double (sub-second precision, what SQLite
// stores in its REAL columns). A Clock is injected where time matters to behaviour (job
// leases), so tests can move it by hand.
#pragma once

#include <functional>

namespace handkin {

using Clock = std::function<double()>;  // Unix seconds

// The system clock, in Unix seconds.
double WallClock();

}  // namespace handkin
