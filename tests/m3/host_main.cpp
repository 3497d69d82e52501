// The vectors on the host, for run-m3-vectors.sh to compare with the M3's.
#include <cstdio>

#include "vectors.hpp"

void vectors_print(const char* line) { std::printf("%s\n", line); }
std::uint64_t vectors_elapsed() { return 0; }
std::uint64_t vectors_mallocs() { return 0; }
void vectors_stack_paint() {}
std::uint64_t vectors_stack_used() { return 0; }

int main() { return vectors_run() ? 0 : 1; }
