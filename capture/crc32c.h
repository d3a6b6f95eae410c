// CRC-32C (Castagnoli polynomial 0x1EDC6F41, reflected 0x82F63B78), the checksum of every
// frame record and index file of a session. It uses the SSE4.2 crc32 instruction when the CPU
// has it (about 8 bytes per 3 cycles, a few GB/s on one core) and a table otherwise; both give
// the same value. Check value: Crc32c("123456789") == 0xE3069283 (RFC 3720, appendix B.4).
#pragma once

#include <cstddef>
#include <cstdint>
#include <span>

namespace footscan {

// Extends `crc` (the value returned for the bytes before, 0 to start) over `data`.
uint32_t Crc32cExtend(uint32_t crc, const void* data, size_t size);

inline uint32_t Crc32c(const void* data, size_t size) { return Crc32cExtend(0, data, size); }
inline uint32_t Crc32c(std::span<const uint8_t> bytes) {
  return Crc32cExtend(0, bytes.data(), bytes.size());
}

// The portable table implementation (exposed so tests can compare both paths).
uint32_t Crc32cExtendPortable(uint32_t crc, const void* data, size_t size);

// True when Crc32cExtend uses the hardware instruction.
bool Crc32cIsHardwareAccelerated();

}  // namespace footscan
