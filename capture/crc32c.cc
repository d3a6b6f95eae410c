#include "capture/crc32c.h"

#include <array>
#include <cstring>

#if defined(__x86_64__)
#include <nmmintrin.h>
#endif

namespace footscan {

namespace {

constexpr uint32_t kPolyReflected = 0x82F63B78u;

constexpr std::array<uint32_t, 256> MakeTable() {
  std::array<uint32_t, 256> table{};
  for (uint32_t i = 0; i < 256; ++i) {
    uint32_t c = i;
    for (int k = 0; k < 8; ++k) c = (c & 1u) ? (c >> 1) ^ kPolyReflected : c >> 1;
    table[i] = c;
  }
  return table;
}

constexpr std::array<uint32_t, 256> kTable = MakeTable();

// Multiplication of two polynomials modulo the CRC-32C polynomial, in the reflected bit order
// of the register (bit 31 = x^0), as in zlib's crc32_combine.
uint32_t MultModP(uint32_t a, uint32_t b) {
  uint32_t m = 1u << 31;
  uint32_t p = 0;
  for (;;) {
    if ((a & m) != 0) {
      p ^= b;
      if ((a & (m - 1)) == 0) break;
    }
    m >>= 1;
    b = (b & 1u) ? (b >> 1) ^ kPolyReflected : b >> 1;
  }
  return p;
}

// x^(8 * bytes) modulo the polynomial: the operator that runs a register over `bytes` zeros.
uint32_t ShiftOperator(uint64_t bytes) {
  uint32_t x2k = 1u << 23;     // x^(8 * 2^k), from x^8 (one byte), squared at each step
  uint32_t result = 1u << 31;  // x^0
  for (uint64_t n = bytes; n != 0; n >>= 1) {
    if ((n & 1u) != 0) result = MultModP(x2k, result);
    x2k = MultModP(x2k, x2k);
  }
  return result;
}

#if defined(__x86_64__)
// One register over p[0, size) with the 8-byte instruction; `c` is the raw register.
__attribute__((target("sse4.2"))) uint64_t RunHardware(uint64_t c, const uint8_t* p,
                                                       size_t size) {
  while (size >= 8) {
    uint64_t w;
    std::memcpy(&w, p, sizeof(w));
    c = _mm_crc32_u64(c, w);
    p += 8;
    size -= 8;
  }
  while (size > 0) {
    c = _mm_crc32_u8(static_cast<uint32_t>(c), *p++);
    --size;
  }
  return c;
}

// The crc32 instruction has latency 3 and throughput 1 per cycle, so one dependent chain runs
// at a third of the unit's speed. Large buffers are cut into three lanes run in parallel, and
// the lane registers are joined by linearity: reg(A|B) = reg(A) * x^(8|B|) + reg0(B)
// (Castagnoli's CRC over GF(2); the combination step is zlib's crc32_combine).
__attribute__((target("sse4.2"))) uint32_t ExtendHardware(uint32_t crc, const uint8_t* p,
                                                          size_t size) {
  uint64_t c = ~crc;
  constexpr size_t kMinLaned = 3 * 4096;
  if (size >= kMinLaned) {
    const size_t lane = size / 24 * 8;
    const uint8_t* a = p;
    const uint8_t* b = p + lane;
    const uint8_t* d = p + 2 * lane;
    uint64_t ca = c, cb = 0, cd = 0;
    for (size_t i = 0; i < lane; i += 8) {
      uint64_t wa, wb, wd;
      std::memcpy(&wa, a + i, 8);
      std::memcpy(&wb, b + i, 8);
      std::memcpy(&wd, d + i, 8);
      ca = _mm_crc32_u64(ca, wa);
      cb = _mm_crc32_u64(cb, wb);
      cd = _mm_crc32_u64(cd, wd);
    }
    const uint32_t shift = ShiftOperator(lane);
    c = MultModP(shift, static_cast<uint32_t>(ca)) ^ static_cast<uint32_t>(cb);
    c = MultModP(shift, static_cast<uint32_t>(c)) ^ static_cast<uint32_t>(cd);
    p += 3 * lane;
    size -= 3 * lane;
  }
  return ~static_cast<uint32_t>(RunHardware(c, p, size));
}

bool DetectHardware() {
  __builtin_cpu_init();
  return __builtin_cpu_supports("sse4.2");
}
#else
bool DetectHardware() { return false; }
#endif

const bool kHasHardware = DetectHardware();

}  // namespace

uint32_t Crc32cExtendPortable(uint32_t crc, const void* data, size_t size) {
  const auto* p = static_cast<const uint8_t*>(data);
  uint32_t c = ~crc;
  for (size_t i = 0; i < size; ++i) c = kTable[(c ^ p[i]) & 0xFFu] ^ (c >> 8);
  return ~c;
}

uint32_t Crc32cExtend(uint32_t crc, const void* data, size_t size) {
#if defined(__x86_64__)
  if (kHasHardware) return ExtendHardware(crc, static_cast<const uint8_t*>(data), size);
#endif
  return Crc32cExtendPortable(crc, data, size);
}

bool Crc32cIsHardwareAccelerated() { return kHasHardware; }

}  // namespace footscan
