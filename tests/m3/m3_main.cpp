// The vectors on a Cortex-M3 (QEMU's lm3s6965evb): lines out and the exit
// status through ARM semihosting, so QEMU's own exit status is the test's.
#include <cstdint>
#include <cstring>

#include "vectors.hpp"

namespace {

// SYS_WRITE0 (0x04), SYS_EXIT (0x18): "bkpt 0xab" with the operation in r0
// and its argument in r1 (ARM semihosting, v2).
std::uintptr_t semihost(std::uintptr_t op, const void* arg) {
  register std::uintptr_t r0 asm("r0") = op;
  register const void* r1 asm("r1") = arg;
  asm volatile("bkpt 0xab" : "+r"(r0) : "r"(r1) : "memory");
  return r0;
}

[[noreturn]] void exit_with(bool ok) {
  // ADP_Stopped_ApplicationExit (0x20026) makes QEMU exit 0; any other reason, 1.
  semihost(0x18, reinterpret_cast<const void*>(ok ? 0x20026 : 0x20023));
  for (;;) {
  }
}

}  // namespace

void vectors_print(const char* line) {
  char buf[128];
  std::size_t n = std::strlen(line);
  if (n > sizeof buf - 2) n = sizeof buf - 2;
  std::memcpy(buf, line, n);
  buf[n] = '\n';
  buf[n + 1] = '\0';
  semihost(0x04, buf);
}

int main() { exit_with(vectors_run()); }
