// Internals shared by the .npy (npz_npy.cc) and .npz (npz.cc) halves of npz.h: the parsed
// header and the validation steps, each throwing ParseError naming file, field and byte offset.
#pragma once

#include <cstdint>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "fitting/npz.h"

namespace footscan::npy_internal {

inline constexpr char kMagic[] = "\x93NUMPY";
inline constexpr size_t kMagicSize = 6;

// Where the header dictionary sits: after magic, version and length (10 or 12 bytes).
struct NpyPrefix {
  size_t header_offset = 0;
  size_t header_length = 0;
};

// The header dictionary, e.g. {'descr': '<f8', 'fortran_order': False, 'shape': (266, 3), }.
struct NpyHeader {
  std::string descr;
  bool fortran_order = false;
  std::vector<int64_t> shape;
};

// Needs at least the first 10 (version 1) or 12 (versions 2, 3) bytes.
NpyPrefix ParsePrefix(std::span<const uint8_t> bytes, const std::string& file,
                      const std::string& field);
NpyHeader ParseHeader(std::string_view text, const std::string& file, const std::string& field);
// '<f8' -> kFloat64; swap is set for big-endian multi-byte data.
NpyDtype ParseDescr(const std::string& descr, bool& swap, const std::string& file,
                    const std::string& field);
// Checks that the shape needs exactly data_bytes (overflow-safe) before anything is allocated.
int64_t CheckedElementCount(const NpyHeader& header, int element_size, uint64_t data_bytes,
                            size_t data_offset, const std::string& file, const std::string& field);
void SwapBytes(std::vector<uint8_t>& data, int element_size);
std::vector<uint8_t> FortranToC(const std::vector<uint8_t>& in, const std::vector<int64_t>& shape,
                                int element_size);

}  // namespace footscan::npy_internal
