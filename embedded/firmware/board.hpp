// Bare-metal support for QEMU's mps2-an500 (Cortex-M7): semihosting output and exit, the SysTick
// counter used to count instructions under `-icount shift=0`, and the stack paint.
// Nothing here allocates; output is formatted by hand (newlib's printf may call malloc).
#pragma once

#include <cstdint>

namespace board {

/// One ARM semihosting call (M profile: BKPT 0xAB, operation in r0, argument in r1).
inline int semihost(int op, const void* arg) {
  register int r0 asm("r0") = op;
  register const void* r1 asm("r1") = arg;
  asm volatile("bkpt 0xab" : "+r"(r0) : "r"(r1) : "memory");
  return r0;
}

/// Write a NUL-terminated string to the host (SYS_WRITE0).
inline void write(const char* s) { semihost(0x04, s); }

/// Stop the emulator: exit code 0 for rc == 0, 1 otherwise (SYS_EXIT, ADP_Stopped_*).
[[noreturn]] inline void exit(int rc) {
  semihost(0x18, reinterpret_cast<const void*>(rc == 0 ? 0x20026 : 0x20024));
  for (;;) {
  }
}

/// A line buffer with hexadecimal output: every number crosses to the host bit for bit.
class Line {
 public:
  Line& text(const char* s) {
    while (*s && n_ < kCap - 2) buf_[n_++] = *s++;
    return *this;
  }
  Line& hex(std::uint32_t v) {
    char tmp[9];
    for (int i = 7; i >= 0; --i) {
      tmp[i] = "0123456789abcdef"[v & 0xF];
      v >>= 4;
    }
    tmp[8] = 0;
    return text(tmp);
  }
  Line& value(float x) {
    std::uint32_t u;
    __builtin_memcpy(&u, &x, 4);
    return text(" ").hex(u);
  }
  Line& value(double x) {
    std::uint64_t u;
    __builtin_memcpy(&u, &x, 8);
    return text(" ").hex(static_cast<std::uint32_t>(u >> 32)).hex(static_cast<std::uint32_t>(u));
  }
  Line& integer(std::uint32_t v) { return text(" ").hex(v); }
  void send() {
    buf_[n_++] = '\n';
    buf_[n_] = 0;
    write(buf_);
    n_ = 0;
  }

 private:
  static constexpr int kCap = 256;
  char buf_[kCap];
  int n_ = 0;
};

// SysTick: 24-bit down-counter on the processor clock (QEMU: the board's 25 MHz SYSCLK, advanced
// by the virtual clock, which under -icount shift=0 moves 1 ns per executed instruction).
inline volatile std::uint32_t& systickCsr() { return *reinterpret_cast<volatile std::uint32_t*>(0xE000E010u); }
inline volatile std::uint32_t& systickRvr() { return *reinterpret_cast<volatile std::uint32_t*>(0xE000E014u); }
inline volatile std::uint32_t& systickCvr() { return *reinterpret_cast<volatile std::uint32_t*>(0xE000E018u); }

inline void startCounter() {
  systickRvr() = 0x00FFFFFFu;
  systickCvr() = 0;
  systickCsr() = 0x5u;  // enable, processor clock, no interrupt
}
inline std::uint32_t counter() { return systickCvr(); }
/// Ticks elapsed between two counter() reads (down-counter, modulo 2^24).
inline std::uint32_t elapsed(std::uint32_t before, std::uint32_t after) { return (before - after) & 0x00FFFFFFu; }

// The stack region from the linker script.
extern "C" std::uint32_t __stack_limit[];
constexpr std::uint32_t kPaint = 0xA5A5A5A5u;

/// Paint the free stack below the caller's frame (leaving a margin for this function itself).
__attribute__((noinline)) inline std::uint32_t* paintStack() {
  std::uint32_t* sp;
  asm volatile("mov %0, sp" : "=r"(sp));
  std::uint32_t* top = sp - 16;
  for (volatile std::uint32_t* p = __stack_limit; p < top; ++p) *p = kPaint;
  return top;
}

/// Bytes of stack used below `top` since paintStack(): the deepest word no longer painted.
inline std::uint32_t stackUsed(const std::uint32_t* top) {
  const volatile std::uint32_t* p = __stack_limit;
  while (p < top && *p == kPaint) ++p;
  return static_cast<std::uint32_t>(reinterpret_cast<std::uintptr_t>(top) - reinterpret_cast<std::uintptr_t>(p));
}

}  // namespace board
