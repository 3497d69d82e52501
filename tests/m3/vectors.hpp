// The target-instruction-set test's vectors: the portable cores run on known
// inputs, each result printed as one "name value" line. Built twice, for the
// host and for a Cortex-M3 under QEMU; run-m3-vectors.sh compares the two.
#pragma once

#include <cstdint>

// Prints one line; the build provides it (stdout on the host, semihosting on the M3).
void vectors_print(const char* line);
// A clock in target ticks (instructions under QEMU's -icount shift=0), 0
// where there is none (the host). Lines whose name starts "m3_" are figures
// of the M3 alone, not compared.
std::uint64_t vectors_elapsed();
// Calls to malloc so far (the M3 build wraps it; 0 on the host, whose unit
// tests count allocations their own way).
std::uint64_t vectors_mallocs();
// Stack depth: paint() marks the free stack below the caller's frame,
// used() is the most of it written since, in bytes (0 on the host).
void vectors_stack_paint();
std::uint64_t vectors_stack_used();
// Runs every vector; false when one failed on its own terms.
bool vectors_run();
