// Reset and the vector table (UM10360 §6.3, Table 50): the initial stack
// pointer, the Cortex-M3's exceptions, then the LPC1768's interrupts that
// this firmware uses; every other one goes to a handler that stops. The
// reset handler copies .data from flash, clears .bss, runs the static
// constructors and calls main().
#include <cstddef>
#include <cstdint>
#include <new>

extern "C" {
extern std::uint32_t _estack, __data_load, __data_start, __data_end, __bss_start, __bss_end;
extern void (*__init_array_start[])();
extern void (*__init_array_end[])();
int main();
void reset_handler();
void timer0_irq_handler();
void uart0_irq_handler();
}

namespace {

[[noreturn]] void stop() {
  for (;;) {
  }
}

void unused_handler() { stop(); }

using Vector = void (*)();

}  // namespace

// Static objects are never destroyed: main() does not return. These stand in
// for the C library's registration of their destructors, which would pull
// in atexit and the heap.
extern "C" {
void* __dso_handle = nullptr;
int __cxa_atexit(void (*)(void*), void*, void*) { return 0; }
}

// Nothing is ever allocated: these only fill the vtable slots of the
// deleting destructors that classes with virtual destructors get, and keep
// the C library's heap out of the image.
void operator delete(void*) noexcept { stop(); }
void operator delete(void*, std::size_t) noexcept { stop(); }

extern "C" void reset_handler() {
  const std::uint32_t* from = &__data_load;
  for (std::uint32_t* to = &__data_start; to < &__data_end;) *to++ = *from++;
  for (std::uint32_t* p = &__bss_start; p < &__bss_end;) *p++ = 0;
  for (auto* f = __init_array_start; f < __init_array_end; ++f) (*f)();
  main();
  stop();
}

// Entry 7 is the boot ROM's checksum of entries 0..6; lpc21isp and openocd's
// lpc1700 flash driver write it (README, "Flashing a board").
__attribute__((section(".vectors"), used)) const Vector kVectors[16 + 35] = {
    reinterpret_cast<Vector>(&_estack),
    reset_handler,
    unused_handler,  // NMI
    unused_handler,  // HardFault
    unused_handler,  // MemManage
    unused_handler,  // BusFault
    unused_handler,  // UsageFault
    nullptr,         // checksum
    nullptr, nullptr, nullptr,
    unused_handler,  // SVCall
    unused_handler,  // DebugMon
    nullptr,
    unused_handler,  // PendSV
    unused_handler,  // SysTick
    unused_handler,       // 0 WDT
    timer0_irq_handler,   // 1 TIMER0
    unused_handler, unused_handler, unused_handler,  // 2..4 TIMER1..3
    uart0_irq_handler,    // 5 UART0
    unused_handler, unused_handler,
    unused_handler, unused_handler, unused_handler, unused_handler, unused_handler, unused_handler,
    unused_handler, unused_handler, unused_handler, unused_handler, unused_handler, unused_handler,
    unused_handler, unused_handler, unused_handler, unused_handler, unused_handler, unused_handler,
    unused_handler, unused_handler, unused_handler, unused_handler, unused_handler, unused_handler,
    unused_handler, unused_handler, unused_handler,
};
