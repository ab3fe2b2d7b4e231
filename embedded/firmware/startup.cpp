// Reset handler and vector table for mps2-an500: FPU on, .data copied, .bss cleared, main().
// Any fault prints one line over semihosting and stops the emulator with exit code 1.
#include <cstdint>

#include "board.hpp"

extern "C" {
extern std::uint32_t _sidata[], _sdata[], _edata[], _sbss[], _ebss[], _estack[];
extern void (*__init_array_start[])();
extern void (*__init_array_end[])();
int main();

[[noreturn]] void Reset_Handler() {
  // CPACR: full access to CP10/CP11 before any floating-point instruction.
  *reinterpret_cast<volatile std::uint32_t*>(0xE000ED88u) |= (0xFu << 20);
  asm volatile("dsb\n isb" ::: "memory");
  for (volatile std::uint32_t *s = _sidata, *d = _sdata; d < _edata;) *d++ = *s++;
  for (volatile std::uint32_t* d = _sbss; d < _ebss;) *d++ = 0;
  for (auto f = __init_array_start; f < __init_array_end; ++f) (*f)();
  board::exit(main());
}

[[noreturn]] void Fault_Handler() {
  board::write("FAULT\n");
  board::exit(1);
}

// The assert hook of newlib would print through stdio (and so reach malloc): trap instead.
[[noreturn]] void __assert_func(const char*, int, const char*, const char*) {
  board::write("ASSERT\n");
  board::exit(1);
}

using Vector = void (*)();
__attribute__((section(".isr_vector"), used)) const Vector kVectors[16] = {
    reinterpret_cast<Vector>(_estack), Reset_Handler, Fault_Handler, Fault_Handler, Fault_Handler,
    Fault_Handler, Fault_Handler, nullptr, nullptr, nullptr, nullptr, Fault_Handler, Fault_Handler,
    nullptr, Fault_Handler, Fault_Handler};
}
