// The machine's fused multiply-add rate for a Highway target: independent accumulator
// chains, enough to cover FMA latency on two pipes.
#pragma once

#include <cstddef>
#include <cstdint>

namespace ell::bench {

// On the Highway target `target` (its bit; 0: the best this CPU supports): runs
// `iterations` rounds of kChains independent vector FMAs and returns the flops done (2 per
// lane per FMA); the lanes of its float vector; its name.
double FmaPeak(std::size_t iterations, std::int64_t target = 0);
int FmaLanes(std::int64_t target = 0);
const char* FmaTargetName(std::int64_t target = 0);

}  // namespace ell::bench
