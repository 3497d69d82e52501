// The vectors on a Cortex-M3 (QEMU's lm3s6965evb): lines out and the exit
// status through ARM semihosting, so QEMU's own exit status is the test's.
#include <cstddef>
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

// The Cortex-M3's SysTick, free running down from 2^24 - 1 on the processor
// clock. QEMU (-icount shift=0) runs one instruction a nanosecond of virtual
// time and clocks SysTick from that time, so its counts are a fixed
// fraction of the instructions executed; vectors_elapsed() returns
// instructions, by a loop of known length timed at start.
volatile std::uint32_t& reg(std::uintptr_t a) { return *reinterpret_cast<volatile std::uint32_t*>(a); }
constexpr std::uintptr_t kSystCsr = 0xE000E010, kSystRvr = 0xE000E014, kSystCvr = 0xE000E018;
std::uint32_t g_last = 0;
std::uint64_t g_ticks = 0;
double g_instructions_per_tick = 0;

std::uint64_t ticks() {
  const std::uint32_t now = reg(kSystCvr);
  g_ticks += (g_last - now) & 0xFFFFFFU;  // it counts down, 24 bits
  g_last = now;
  return g_ticks;
}

void systick_start() {
  reg(kSystRvr) = 0xFFFFFFU;
  reg(kSystCvr) = 0;
  reg(kSystCsr) = 0x5;  // enable, processor clock, no interrupt
  g_last = reg(kSystCvr);
  // 2 instructions an iteration (subs, bne): 2 000 000 in all.
  const std::uint64_t t0 = ticks();
  std::uint32_t n = 1000000;
  asm volatile("1: subs %0, %0, #1\n bne 1b" : "+r"(n));
  const std::uint64_t t1 = ticks();
  g_instructions_per_tick = t1 > t0 ? 2000000.0 / static_cast<double>(t1 - t0) : 0;
}

}  // namespace

// Every malloc goes through here (-Wl,--wrap=malloc): the firmware has no
// heap, so the per-sample path must never call it. (snprintf's %e does, on
// the C library's own allocator: that is why this image has a heap at all.)
extern "C" {
void* __real_malloc(std::size_t n);
std::uint64_t g_mallocs = 0;
void* __wrap_malloc(std::size_t n) {
  ++g_mallocs;
  return __real_malloc(n);
}
}
std::uint64_t vectors_mallocs() { return g_mallocs; }

// 8 KiB below the painting frame, far above anything the heap reaches.
constexpr std::uint32_t kPaint = 0xA5C3A5C3U;
constexpr std::size_t kPaintWords = 2048;
std::uint32_t* g_paint_top = nullptr;

__attribute__((noinline)) void vectors_stack_paint() {
  std::uint32_t here = 0;
  asm volatile("mov %0, sp" : "=r"(here));
  g_paint_top = reinterpret_cast<std::uint32_t*>(here) - 16;  // clear of this frame
  for (std::size_t k = 1; k <= kPaintWords; ++k) g_paint_top[-static_cast<std::ptrdiff_t>(k)] = kPaint;
}

std::uint64_t vectors_stack_used() {
  std::size_t k = kPaintWords;
  while (k > 0 && g_paint_top[-static_cast<std::ptrdiff_t>(k)] == kPaint) --k;
  return 4U * k;  // bytes below the painting frame that were written
}

std::uint64_t vectors_elapsed() {
  return static_cast<std::uint64_t>(static_cast<double>(ticks()) * g_instructions_per_tick);
}

void vectors_print(const char* line) {
  char buf[128];
  std::size_t n = std::strlen(line);
  if (n > sizeof buf - 2) n = sizeof buf - 2;
  std::memcpy(buf, line, n);
  buf[n] = '\n';
  buf[n + 1] = '\0';
  semihost(0x04, buf);
}

int main() {
  systick_start();
  exit_with(vectors_run());
}
