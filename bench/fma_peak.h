// The machine's fused multiply-add rate for the current Highway target: independent
// accumulator chains, enough to cover FMA latency on two pipes.
#pragma once

#include <cstddef>

namespace ell::bench {

// Runs `iterations` rounds of kChains independent vector FMAs; returns the flops done
// (2 per lane per FMA).
double FmaPeak(std::size_t iterations);
// Lanes of a float vector and name of the target FmaPeak runs now.
int FmaLanes();
const char* FmaTargetName();

}  // namespace ell::bench
