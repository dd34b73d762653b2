// What the benchmarks share: the machine's description, the experiment switches read from the
// environment, and the phantom those switches describe.
#pragma once

#include <functional>
#include <map>
#include <string>

#include "core/phantom/phantom.h"

namespace handkin::bench {

double Now();  // seconds, monotonic

// "2 cores, AMD EPYC ..." from /proc/cpuinfo.
std::string Machine();

// Calls f(key, value) for each "key=value" of the comma-separated list in the environment
// variable, if it is set: the benchmarks' experiment switches (NaN for a value that is not a
// number).
void ForEachSetting(const char* variable, const std::function<void(const std::string&, double)>& f);

// The same against a table of the keys a benchmark knows: each setter called with its value.
// An unknown key (a typo) or a value that is not a number is named on stderr and nothing is
// applied: false.
using SettingTable = std::map<std::string, std::function<void(double)>>;
bool ApplySettings(const char* variable, const SettingTable& table);

// Applies HANDKIN_BENCH_PHANTOM="jitter=0,slice=0,threshold=0,slab=0,banding=0,noise=0,
// voxel=0.76,acq=0.76,seed=3,voxel_z=0.8,offset=-0.1,scale=0.8,PD5=0.7" to `p`.
void ApplyPhantomSettings(PhantomOptions& p);

}  // namespace handkin::bench
