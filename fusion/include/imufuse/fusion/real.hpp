// The numeric core's arithmetic type. double on every host build. The
// LPC1768 firmware builds the core with IMUFUSE_FUSION_FLOAT: its Cortex-M3
// has no FPU, and in software a fused sample in float takes 0.66 of the
// instructions it takes in double, and half the RAM (README, "a fused sample
// on the M3"). The source is the same for both; tests/m3 runs each on the M3
// against the host's double build.
#pragma once

namespace imufuse::fusion {

#ifdef IMUFUSE_FUSION_FLOAT
using Real = float;
#else
using Real = double;
#endif

}  // namespace imufuse::fusion
