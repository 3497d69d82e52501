// The target-instruction-set test's vectors: the portable cores run on known
// inputs, each result printed as one "name value" line. Built twice, for the
// host and for a Cortex-M3 under QEMU; run-m3-vectors.sh compares the two.
#pragma once

// Prints one line; the build provides it (stdout on the host, semihosting on the M3).
void vectors_print(const char* line);
// Runs every vector; false when one failed on its own terms.
bool vectors_run();
