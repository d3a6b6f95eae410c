// Reading and writing SUPR-format model files (.npz, the keys of SUPR-FORMAT.md), e.g. a
// user's own copy of SUPR / SUPR-Foot or the project's own foot model.
//
//   SuprModel model = LoadSuprModel("supr_foot_right.npz");
//   SaveSuprModel("copy.npz", model);   // float64 arrays, int32 faces/kinematic tree
//
// Loading accepts float32 or float64 arrays, any V, J, B (full SUPR body files too), int32,
// int64 or uint32/uint64 integer arrays, and a root parent given as any out-of-range sentinel
// (4294967295, -1). Errors are ParseError naming the file, the key and the expected shape.
// Released pickled-dict `.npy` files are converted once with tools/scripts/convert_supr_npy.py
// (docs/models.md).
#pragma once

#include <filesystem>
#include <string>

#include "fitting/supr_model.h"

namespace footscan {

// The footscan revision of the model file layout, stored as the optional key
// `footscan_format_version` by SaveSuprModel (files without it, e.g. released SUPR files, are
// read the same way).
inline constexpr int kSuprFileFormatVersion = 1;

// Reads a SUPR-format .npz. Required keys: v_template, shapedirs, posedirs, weights,
// kintree_table, J_regressor, f; optional: J (ignored), joint_names. Throws ParseError (bad
// content, naming file and key), IoError (cannot open). The name is the file stem.
SuprModel LoadSuprModel(const std::filesystem::path& path);

struct SuprSaveOptions {
  bool compress = true;  // deflate each array (false: stored, bigger but mmap-friendly)
};

// Writes the model as .npz with float64 arrays and int32 `kintree_table` and `f` (root parent
// 4294967295 as uint32 in SUPR files is written as int32 -1), plus `footscan_format_version`
// and `joint_names` (UTF-8 bytes, one name per line) when known. Deterministic: the same model
// gives a byte-identical file. Atomic (temporary file, then rename). Throws InvalidArgument
// for an inconsistent model, IoError when writing fails.
void SaveSuprModel(const std::filesystem::path& path, const SuprModel& model,
                   const SuprSaveOptions& options = {});

// Checks sizes and structure (shapes agree, parents precede children, faces in range,
// finite values); throws InvalidArgument naming `context` and the failing member.
void ValidateSuprModel(const SuprModel& model, const std::string& context);

}  // namespace footscan
