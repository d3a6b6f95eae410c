#include "fitting/supr_io.h"

#include <fmt/format.h>

#include <cmath>
#include <limits>
#include <optional>

#include "core/error.h"
#include "core/logging.h"
#include "fitting/npz.h"

namespace footscan {

namespace {

using RowMajorMatrix = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;

// Reads one key of the model file, checking presence, rank and (where known) dimensions.
// expected[k] < 0 means "any"; `meaning` names the dimensions in error messages.
class ModelFileReader {
 public:
  explicit ModelFileReader(const std::filesystem::path& path) : npz_(path), file_(path.string()) {}

  NpyArray Get(const std::string& key, std::vector<int64_t> expected, const std::string& meaning,
               bool integer) const {
    if (!npz_.Has(key)) {
      std::string present;
      for (const std::string& k : npz_.keys()) present += (present.empty() ? "" : ", ") + k;
      throw ParseError(file_, key,
                       fmt::format("missing key (a SUPR model file needs v_template, shapedirs, "
                                   "posedirs, weights, kintree_table, J_regressor, f; this file "
                                   "has: {})",
                                   present));
    }
    NpyArray array = npz_.Read(key);
    CheckDtype(key, array, integer);
    bool ok = array.shape.size() == expected.size();
    for (size_t k = 0; ok && k < expected.size(); ++k) {
      ok = expected[k] < 0 || expected[k] == array.shape[k];
    }
    if (!ok) {
      throw ParseError(file_, key,
                       fmt::format("shape {}, expected {}", array.ShapeString(), meaning));
    }
    return array;
  }

  bool Has(const std::string& key) const { return npz_.Has(key); }
  NpyArray Read(const std::string& key) const { return npz_.Read(key); }
  const std::string& file() const { return file_; }

 private:
  void CheckDtype(const std::string& key, const NpyArray& array, bool integer) const {
    const bool is_float = NpyDtypeIsFloat(array.dtype);
    const bool is_int = array.dtype == NpyDtype::kInt32 || array.dtype == NpyDtype::kInt64 ||
                        array.dtype == NpyDtype::kUInt32 || array.dtype == NpyDtype::kUInt64;
    if (integer && !is_int) {
      throw ParseError(file_, key,
                       fmt::format("dtype {}, expected an integer array (int32, int64, uint32 or "
                                   "uint64)",
                                   NpyDtypeDescr(array.dtype)));
    }
    if (!integer && !is_float) {
      throw ParseError(file_, key,
                       fmt::format("dtype {}, expected float32 or float64",
                                   NpyDtypeDescr(array.dtype)));
    }
  }

  NpzReader npz_;
  std::string file_;
};

// Copies a C-order float array into a (rows x cols) matrix, rejecting NaN and infinity.
Eigen::MatrixXd ToMatrix(const NpyArray& array, int64_t rows, int64_t cols,
                         const std::string& file, const std::string& key) {
  const std::vector<double> values = array.ToDoubles();
  for (size_t i = 0; i < values.size(); ++i) {
    if (!std::isfinite(values[i])) {
      throw ParseError(file, key, fmt::format("element {} is {}, expected a finite value", i,
                                              values[i]));
    }
  }
  return Eigen::Map<const RowMajorMatrix>(values.data(), rows, cols);
}

std::string BytesToString(const NpyArray& array) {
  return std::string(array.data.begin(), array.data.end());
}

std::vector<std::string> SplitLines(const std::string& text) {
  std::vector<std::string> lines;
  size_t start = 0;
  while (start < text.size()) {
    const size_t end = text.find('\n', start);
    lines.push_back(text.substr(start, end == std::string::npos ? end : end - start));
    if (end == std::string::npos) break;
    start = end + 1;
  }
  return lines;
}

// Parents from kintree_table row 0; the root's parent may be any out-of-range sentinel.
std::vector<int> ParentsFromKintree(const NpyArray& kintree, int64_t nj, const std::string& file) {
  const std::vector<int64_t> table = kintree.ToInt64s();
  std::vector<int> parents(nj);
  for (int64_t j = 0; j < nj; ++j) {
    const int64_t id = table[nj + j];
    if (id != j) {
      throw ParseError(file, "kintree_table",
                       fmt::format("row 1 (joint ids) has {} in column {}, expected {}: footscan "
                                   "needs joints numbered in column order",
                                   id, j, j));
    }
    const int64_t parent = table[j];
    if (j == 0) {
      parents[0] = -1;  // 4294967295, -1 or any other out-of-range sentinel
      if (parent >= 0 && parent < nj) {
        throw ParseError(file, "kintree_table",
                         fmt::format("column 0 (the root) has parent {}, expected a sentinel "
                                     "outside 0..{} (e.g. -1 or 4294967295)",
                                     parent, nj - 1));
      }
      continue;
    }
    if (parent < 0 || parent >= j) {
      throw ParseError(
          file, "kintree_table",
          fmt::format("joint {} has parent {}: parents must precede their children (0 <= parent "
                      "< joint); this file does not order its joints that way, reorder them "
                      "(and the matching columns of weights, posedirs and J_regressor rows)",
                      j, parent));
    }
    parents[j] = static_cast<int>(parent);
  }
  return parents;
}

FaceMatrix FacesFromArray(const NpyArray& f, int64_t nv, const std::string& file) {
  const std::vector<int64_t> values = f.ToInt64s();
  FaceMatrix faces(f.shape[0], 3);
  for (size_t i = 0; i < values.size(); ++i) {
    if (values[i] < 0 || values[i] >= nv) {
      throw ParseError(file, "f",
                       fmt::format("face {} has vertex index {}, expected 0..{}", i / 3, values[i],
                                   nv - 1));
    }
    faces(i / 3, i % 3) = static_cast<int>(values[i]);
  }
  return faces;
}

// J_regressor as (3J, 3V+1); a (J, V) SMPL-style regressor is expanded per axis with a zero
// bias column.
Eigen::MatrixXd ReadRegressor(const ModelFileReader& reader, int64_t nv, int64_t nj) {
  NpyArray array = reader.Has("J_regressor") ? reader.Read("J_regressor") : NpyArray();
  if (array.shape.size() == 2 && array.shape[0] == nj && array.shape[1] == nv &&
      NpyDtypeIsFloat(array.dtype)) {
    const Eigen::MatrixXd small = ToMatrix(array, nj, nv, reader.file(), "J_regressor");
    Eigen::MatrixXd full = Eigen::MatrixXd::Zero(3 * nj, 3 * nv + 1);
    for (int64_t j = 0; j < nj; ++j) {
      for (int64_t v = 0; v < nv; ++v) {
        for (int a = 0; a < 3; ++a) full(3 * j + a, 3 * v + a) = small(j, v);
      }
    }
    return full;
  }
  array = reader.Get("J_regressor", {3 * nj, 3 * nv + 1},
                     fmt::format("(3J, 3V+1) = ({}, {}) for J = {} joints, V = {} vertices",
                                 3 * nj, 3 * nv + 1, nj, nv),
                     false);
  return ToMatrix(array, 3 * nj, 3 * nv + 1, reader.file(), "J_regressor");
}

}  // namespace

SuprModel LoadSuprModel(const std::filesystem::path& path) {
  const ModelFileReader reader(path);
  const std::string& file = reader.file();
  if (reader.Has("footscan_format_version")) {
    const std::vector<int64_t> version = reader.Read("footscan_format_version").ToInt64s();
    if (version.size() != 1 || version[0] < 1 || version[0] > kSuprFileFormatVersion) {
      throw ParseError(file, "footscan_format_version",
                       fmt::format("expected one value in 1..{} (a newer footscan wrote this "
                                   "file?)",
                                   kSuprFileFormatVersion));
    }
  }
  SuprModel model;
  model.name = path.stem().string();
  const NpyArray v_template = reader.Get("v_template", {-1, 3}, "(V, 3)", false);
  const int64_t nv = v_template.shape[0];
  const NpyArray kintree = reader.Get("kintree_table", {2, -1}, "(2, J)", true);
  const int64_t nj = kintree.shape[1];
  if (nv < 1 || nj < 1) {
    throw ParseError(file, nv < 1 ? "v_template" : "kintree_table", "needs at least one entry");
  }
  const std::string v_text = fmt::format("V = {} vertices (from v_template)", nv);
  const std::string j_text = fmt::format("J = {} joints (from kintree_table)", nj);
  const NpyArray shapedirs =
      reader.Get("shapedirs", {nv, 3, -1}, fmt::format("(V, 3, B) with {}", v_text), false);
  const NpyArray posedirs = reader.Get(
      "posedirs", {nv, 3, 4 * nj},
      fmt::format("(V, 3, 4J) = ({}, 3, {}) with {}, {}", nv, 4 * nj, v_text, j_text), false);
  const NpyArray weights = reader.Get(
      "weights", {nv, nj}, fmt::format("(V, J) = ({}, {}) with {}, {}", nv, nj, v_text, j_text),
      false);
  const NpyArray f = reader.Get("f", {-1, 3}, "(F, 3)", true);

  model.v_template = ToMatrix(v_template, nv, 3, file, "v_template");
  model.shapedirs = ToMatrix(shapedirs, 3 * nv, shapedirs.shape[2], file, "shapedirs");
  model.posedirs = ToMatrix(posedirs, 3 * nv, 4 * nj, file, "posedirs");
  model.weights = ToMatrix(weights, nv, nj, file, "weights");
  model.parents = ParentsFromKintree(kintree, nj, file);
  model.j_regressor = ReadRegressor(reader, nv, nj);
  model.faces = FacesFromArray(f, nv, file);
  // Optional UTF-8 text keys written by footscan; other writers' versions are skipped.
  auto text = [&](const std::string& key) -> std::optional<std::string> {
    if (!reader.Has(key)) return std::nullopt;
    try {
      const NpyArray array = reader.Read(key);
      if (array.dtype == NpyDtype::kUInt8 && array.shape.size() == 1) return BytesToString(array);
    } catch (const ParseError&) {
    }
    FOOTSCAN_LOG_WARN("fitting", "{}: ignoring key '{}' (expected a 1-D uint8 UTF-8 array)", file,
                      key);
    return std::nullopt;
  };
  if (const auto names = text("joint_names")) {
    model.joint_names = SplitLines(*names);
    if (static_cast<int64_t>(model.joint_names.size()) != nj) {
      throw ParseError(file, "joint_names",
                       fmt::format("{} names, expected one per joint ({})",
                                   model.joint_names.size(), nj));
    }
    // What ValidateSuprModel requires of a model, so a loaded model is always a valid one.
    for (size_t j = 0; j < model.joint_names.size(); ++j) {
      if (model.joint_names[j].empty()) {
        throw ParseError(file, "joint_names",
                         fmt::format("name {} (line {}) is empty, expected one non-empty name "
                                     "per line",
                                     j, j + 1));
      }
    }
  }
  if (const auto name = text("name")) model.name = *name;
  const double worst_sum =
      (model.weights.rowwise().sum().array() - 1.0).abs().maxCoeff();
  if (worst_sum > 1e-4) {
    FOOTSCAN_LOG_WARN("fitting", "{}: skinning weight rows sum to 1 within {:.2g} only", file,
                      worst_sum);
  }
  return model;
}

void ValidateSuprModel(const SuprModel& model, const std::string& context) {
  const long nv = model.v_template.rows();
  const long nj = static_cast<long>(model.parents.size());
  auto fail = [&](const std::string& member, const std::string& what) {
    throw InvalidArgument(fmt::format("{}: SuprModel::{} {}", context, member, what));
  };
  auto check_size = [&](const std::string& member, const Eigen::MatrixXd& m, long rows,
                        long cols) {
    if (m.rows() != rows || (cols >= 0 && m.cols() != cols)) {
      fail(member, fmt::format("is {} x {}, expected {} x {}", m.rows(), m.cols(), rows,
                               cols >= 0 ? std::to_string(cols) : std::string("B")));
    }
    if (!m.allFinite()) fail(member, "has a NaN or infinite entry");
  };
  if (nv < 1) fail("v_template", "is empty");
  if (nj < 1) fail("parents", "is empty");
  if (!model.v_template.allFinite()) fail("v_template", "has a NaN or infinite entry");
  check_size("shapedirs", model.shapedirs, 3 * nv, -1);
  check_size("posedirs", model.posedirs, 3 * nv, 4 * nj);
  check_size("weights", model.weights, nv, nj);
  check_size("j_regressor", model.j_regressor, 3 * nj, 3 * nv + 1);
  if (model.parents[0] != -1) fail("parents", "[0] must be -1 (the root)");
  for (long j = 1; j < nj; ++j) {
    if (model.parents[j] < 0 || model.parents[j] >= j) {
      fail("parents", fmt::format("[{}] = {}: parents must precede their children", j,
                                  model.parents[j]));
    }
  }
  if (model.faces.size() > 0 && (model.faces.minCoeff() < 0 || model.faces.maxCoeff() >= nv)) {
    fail("faces", fmt::format("has a vertex index outside 0..{}", nv - 1));
  }
  if (!model.joint_names.empty() && static_cast<long>(model.joint_names.size()) != nj) {
    fail("joint_names", fmt::format("has {} names for {} joints", model.joint_names.size(), nj));
  }
  for (size_t j = 0; j < model.joint_names.size(); ++j) {
    const std::string& n = model.joint_names[j];
    if (n.empty() || n.find('\n') != std::string::npos) {
      fail("joint_names", fmt::format("[{}] = '{}': names must be non-empty, without newlines", j,
                                      n));
    }
  }
}

void SaveSuprModel(const std::filesystem::path& path, const SuprModel& model,
                   const SuprSaveOptions& options) {
  ValidateSuprModel(model, path.string());
  const int64_t nv = model.num_vertices(), nj = model.num_joints();
  const int64_t nb = model.num_shape_coeffs(), nf = model.num_faces();
  auto doubles = [](const auto& matrix, std::vector<int64_t> shape) {
    const RowMajorMatrix row_major = matrix;
    return NpyArray::FromDoubles(std::move(shape),
                                 std::span<const double>(row_major.data(), row_major.size()));
  };
  // Rest joints J (unused by the forward pass, kept for SUPR compatibility).
  Eigen::VectorXd shaped(3 * nv + 1);
  for (int64_t v = 0; v < nv; ++v) shaped.segment<3>(3 * v) = model.v_template.row(v).transpose();
  shaped(3 * nv) = 1.0;
  const Eigen::VectorXd joints = model.j_regressor * shaped;

  std::vector<int32_t> kintree(2 * nj);
  for (int64_t j = 0; j < nj; ++j) {
    kintree[j] = model.parents[j];
    kintree[nj + j] = static_cast<int32_t>(j);
  }
  const std::vector<int32_t> faces(model.faces.data(), model.faces.data() + model.faces.size());
  const int32_t version = kSuprFileFormatVersion;

  NpzWriter writer;
  writer.Add("footscan_format_version", NpyArray::FromInt32s({1}, {&version, 1}));
  writer.Add("v_template", doubles(model.v_template, {nv, 3}));
  writer.Add("shapedirs", doubles(model.shapedirs, {nv, 3, nb}));
  writer.Add("posedirs", doubles(model.posedirs, {nv, 3, 4 * nj}));
  writer.Add("weights", doubles(model.weights, {nv, nj}));
  writer.Add("kintree_table", NpyArray::FromInt32s({2, nj}, kintree));
  writer.Add("J_regressor", doubles(model.j_regressor, {3 * nj, 3 * nv + 1}));
  writer.Add("f", NpyArray::FromInt32s({nf, 3}, faces));
  writer.Add("J", NpyArray::FromDoubles({nj, 3}, {joints.data(), static_cast<size_t>(3 * nj)}));
  if (!model.joint_names.empty()) {
    std::string names;
    for (const std::string& n : model.joint_names) names += (names.empty() ? "" : "\n") + n;
    writer.Add("joint_names",
               NpyArray::FromBytes({reinterpret_cast<const uint8_t*>(names.data()), names.size()}));
  }
  if (!model.name.empty()) {
    writer.Add("name", NpyArray::FromBytes({reinterpret_cast<const uint8_t*>(model.name.data()),
                                            model.name.size()}));
  }
  writer.Write(path, NpzWriteOptions{.compress = options.compress});
}

}  // namespace footscan
