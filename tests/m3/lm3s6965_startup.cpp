// The test image's own start: the two vectors QEMU needs (stack, reset),
// .data and .bss, the static constructors, main().
#include <cstdint>

extern "C" {
extern std::uint32_t _estack, __data_load, __data_start, __data_end, __bss_start, __bss_end;
extern void (*__init_array_start[])();
extern void (*__init_array_end[])();
int main();
void m3_reset();
void* __dso_handle = nullptr;
int __cxa_atexit(void (*)(void*), void*, void*) { return 0; }  // nothing is destroyed: main never returns
}

extern "C" void m3_reset() {
  const std::uint32_t* from = &__data_load;
  for (std::uint32_t* to = &__data_start; to < &__data_end;) *to++ = *from++;
  for (std::uint32_t* p = &__bss_start; p < &__bss_end;) *p++ = 0;
  for (auto* f = __init_array_start; f < __init_array_end; ++f) (*f)();
  main();
  for (;;) {
  }
}

__attribute__((section(".vectors"), used)) void (*const kM3Vectors[2])() = {
    reinterpret_cast<void (*)()>(&_estack), m3_reset};
