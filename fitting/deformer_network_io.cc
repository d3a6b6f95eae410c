// The deformer weights file (.npz, format "footscan-deformer" version 1; keys in
// docs/deformer-network.md) and the checked .npz helpers shared with the dataset file.
#include "core/error.h"
#include "fitting/deformer_internal.h"
#include "fitting/deformer_network.h"

#include <fmt/format.h>

#include <cmath>
#include <cstring>
#include <limits>

namespace footscan {

namespace deformer_internal {

NpyArray FloatArray(std::vector<int64_t> shape, const float* data) {
  NpyArray array;
  array.dtype = NpyDtype::kFloat32;
  array.shape = std::move(shape);
  const size_t bytes = static_cast<size_t>(array.num_elements()) * sizeof(float);
  array.data.resize(bytes);
  if (bytes > 0) std::memcpy(array.data.data(), data, bytes);  // x86-64: little-endian
  return array;
}

NpyArray Int32Array(std::vector<int64_t> shape, const std::vector<int32_t>& values) {
  return NpyArray::FromInt32s(std::move(shape), values);
}

NpyArray StringArray(const std::string& text) {
  return NpyArray::FromBytes({reinterpret_cast<const uint8_t*>(text.data()), text.size()});
}

CheckedNpz::CheckedNpz(const std::string& path, const std::string& what)
    : npz_(path), file_(path), what_(what) {}

void CheckedNpz::Fail(const std::string& key, const std::string& expectation) const {
  throw ParseError(file_, key, expectation);
}

NpyArray CheckedNpz::Get(const std::string& key) const {
  if (!npz_.Has(key)) {
    std::string present;
    for (const std::string& k : npz_.keys()) present += (present.empty() ? "" : ", ") + k;
    Fail(key, fmt::format("missing key, a {} file needs it (this file has: {}); see "
                          "docs/deformer-network.md",
                          what_, present));
  }
  return npz_.Read(key);
}

std::vector<float> CheckedNpz::Floats(const std::string& key,
                                      const std::vector<int64_t>& shape) const {
  const NpyArray array = Get(key);
  if (!NpyDtypeIsFloat(array.dtype)) {
    Fail(key, fmt::format("dtype {}, expected float32 or float64", NpyDtypeDescr(array.dtype)));
  }
  if (array.shape != shape) {
    NpyArray expected;
    expected.shape = shape;
    Fail(key, fmt::format("shape {}, expected {}", array.ShapeString(), expected.ShapeString()));
  }
  const std::vector<double> values = array.ToDoubles();
  std::vector<float> result(values.size());
  for (size_t i = 0; i < values.size(); ++i) {
    if (!std::isfinite(values[i]) || std::abs(values[i]) > std::numeric_limits<float>::max()) {
      Fail(key, fmt::format("element {} is {}, expected a finite float32 value", i, values[i]));
    }
    result[i] = static_cast<float>(values[i]);
  }
  return result;
}

std::vector<int64_t> CheckedNpz::Ints(const std::string& key, int rank,
                                      std::vector<int64_t>* shape) const {
  const NpyArray array = Get(key);
  const bool is_int = array.dtype == NpyDtype::kInt32 || array.dtype == NpyDtype::kInt64 ||
                      array.dtype == NpyDtype::kUInt32 || array.dtype == NpyDtype::kUInt64;
  if (!is_int) {
    Fail(key, fmt::format("dtype {}, expected an integer array", NpyDtypeDescr(array.dtype)));
  }
  if (static_cast<int>(array.shape.size()) != rank) {
    Fail(key, fmt::format("shape {}, expected {} dimension(s)", array.ShapeString(), rank));
  }
  if (shape != nullptr) *shape = array.shape;
  try {
    return array.ToInt64s();
  } catch (const InvalidArgument& e) {
    Fail(key, e.what());
  }
}

double CheckedNpz::Scalar(const std::string& key) const {
  const NpyArray array = Get(key);
  if (!NpyDtypeIsFloat(array.dtype) || array.num_elements() != 1) {
    Fail(key, fmt::format("dtype {} shape {}, expected one float value", NpyDtypeDescr(array.dtype),
                          array.ShapeString()));
  }
  const double value = array.ToDoubles()[0];
  if (!std::isfinite(value)) Fail(key, fmt::format("{}, expected a finite value", value));
  return value;
}

std::string CheckedNpz::String(const std::string& key) const {
  const NpyArray array = Get(key);
  if (array.dtype != NpyDtype::kUInt8 || array.shape.size() != 1) {
    Fail(key, fmt::format("dtype {} shape {}, expected a 1-D uint8 array (UTF-8 text)",
                          NpyDtypeDescr(array.dtype), array.ShapeString()));
  }
  return std::string(array.data.begin(), array.data.end());
}

void CheckedNpz::CheckFormat(const std::string& format, int version) const {
  const std::string found = String("format");
  if (found != format) {
    Fail("format", fmt::format("\"{}\", expected \"{}\"", found, format));
  }
  std::vector<int64_t> shape;
  const std::vector<int64_t> versions = Ints("version", 1, &shape);
  if (versions.size() != 1 || versions[0] != version) {
    Fail("version", fmt::format("{}, expected [{}] (this build reads version {})",
                                fmt::join(versions, ", "), version, version));
  }
}

}  // namespace deformer_internal

namespace {

constexpr char kDeformerFormat[] = "footscan-deformer";
constexpr int kDeformerVersion = 1;

using deformer_internal::CheckedNpz;
using RowMajorFloats = Eigen::Matrix<float, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;

std::vector<int32_t> ToInt32s(const std::vector<int>& values) {
  return std::vector<int32_t>(values.begin(), values.end());
}

// A count read from the file: 1 value in [low, high].
int CountFromFile(const CheckedNpz& npz, const std::string& key, int64_t value, int64_t low,
                  int64_t high) {
  if (value < low || value > high) {
    npz.Fail(key, fmt::format("{}, expected a count in [{}, {}]", value, low, high));
  }
  return static_cast<int>(value);
}

std::vector<int> Widths(const CheckedNpz& npz, const std::string& key) {
  const std::vector<int64_t> values = npz.Ints(key, 1, nullptr);
  std::vector<int> widths;
  for (size_t i = 0; i < values.size(); ++i) {
    widths.push_back(CountFromFile(npz, fmt::format("{}[{}]", key, i), values[i], 1, 100000));
  }
  return widths;
}

}  // namespace

void DeformerNetwork::Save(const std::string& path) const {
  using deformer_internal::FloatArray;
  using deformer_internal::Int32Array;
  NpzWriter writer;
  writer.Add("format", deformer_internal::StringArray(kDeformerFormat));
  writer.Add("version", Int32Array({1}, {kDeformerVersion}));
  writer.Add("layout",
             Int32Array({3}, {layout_.num_joints, layout_.num_shape, layout_.num_vertices}));
  const auto& arch = architecture_;
  writer.Add("encoder_widths", Int32Array({static_cast<int64_t>(arch.encoder_widths.size())},
                                          ToInt32s(arch.encoder_widths)));
  writer.Add("latent_size", Int32Array({1}, {arch.latent_size}));
  writer.Add("decoder_widths", Int32Array({static_cast<int64_t>(arch.decoder_widths.size())},
                                          ToInt32s(arch.decoder_widths)));
  const double slope = arch.negative_slope, scale = output_scale_m_;
  writer.Add("negative_slope", NpyArray::FromDoubles({1}, {&slope, 1}));
  writer.Add("output_scale_m", NpyArray::FromDoubles({1}, {&scale, 1}));
  writer.Add("mask", FloatArray({mask_.size()}, mask_.data()));
  writer.Add("input_shift", FloatArray({input_shift_.size()}, input_shift_.data()));
  writer.Add("input_scale", FloatArray({input_scale_.size()}, input_scale_.data()));
  for (size_t l = 0; l < layers_.size(); ++l) {
    const RowMajorFloats weight = layers_[l].weight;  // (out, in) in C order
    writer.Add(fmt::format("W_{}", l), FloatArray({weight.rows(), weight.cols()}, weight.data()));
    writer.Add(fmt::format("b_{}", l),
               FloatArray({layers_[l].bias.size()}, layers_[l].bias.data()));
  }
  writer.Write(path);
}

DeformerNetwork DeformerNetwork::Load(const std::string& path) {
  const CheckedNpz npz(path, "deformer network");
  npz.CheckFormat(kDeformerFormat, kDeformerVersion);
  std::vector<int64_t> shape;
  const std::vector<int64_t> counts = npz.Ints("layout", 1, &shape);
  if (counts.size() != 3) {
    npz.Fail("layout", fmt::format("{} values, expected 3 (num_joints, num_shape, num_vertices)",
                                   counts.size()));
  }
  DeformerLayout layout;
  layout.num_joints = CountFromFile(npz, "layout[0] (num_joints)", counts[0], 1, 1000000);
  layout.num_shape = CountFromFile(npz, "layout[1] (num_shape)", counts[1], 0, 1000000);
  layout.num_vertices = CountFromFile(npz, "layout[2] (num_vertices)", counts[2], 1, 1000000);
  DeformerArchitecture arch;
  arch.encoder_widths = Widths(npz, "encoder_widths");
  arch.decoder_widths = Widths(npz, "decoder_widths");
  const std::vector<int64_t> latent = npz.Ints("latent_size", 1, &shape);
  if (latent.size() != 1) npz.Fail("latent_size", "expected one value");
  arch.latent_size = CountFromFile(npz, "latent_size", latent[0], 1, 100000);
  arch.negative_slope = npz.Scalar("negative_slope");
  if (!(arch.negative_slope >= 0.0 && arch.negative_slope < 1.0)) {
    npz.Fail("negative_slope", fmt::format("{}, expected a value in [0, 1)", arch.negative_slope));
  }
  DeformerNetwork network(layout, arch, 0);
  const double scale = npz.Scalar("output_scale_m");
  if (!(scale > 0.0)) npz.Fail("output_scale_m", fmt::format("{}, expected > 0", scale));
  network.output_scale_m_ = static_cast<float>(scale);

  const int64_t nv = layout.num_vertices, ni = layout.input_size();
  const std::vector<float> mask = npz.Floats("mask", {nv});
  for (int64_t v = 0; v < nv; ++v) {
    if (!(mask[v] >= 0.0f && mask[v] <= 1.0f)) {
      npz.Fail("mask", fmt::format("element {} is {}, expected a value in [0, 1]", v, mask[v]));
    }
  }
  network.mask_ = Eigen::Map<const Eigen::VectorXf>(mask.data(), nv);
  const std::vector<float> shift = npz.Floats("input_shift", {ni});
  const std::vector<float> input_scale = npz.Floats("input_scale", {ni});
  for (int64_t i = 0; i < ni; ++i) {
    if (!(input_scale[i] > 0.0f)) {
      npz.Fail("input_scale", fmt::format("element {} is {}, expected > 0", i, input_scale[i]));
    }
  }
  network.input_shift_ = Eigen::Map<const Eigen::VectorXf>(shift.data(), ni);
  network.input_scale_ = Eigen::Map<const Eigen::VectorXf>(input_scale.data(), ni);

  const std::vector<int> sizes = arch.LayerSizes(layout);
  for (int l = 0; l < arch.num_layers(); ++l) {
    const std::vector<float> w = npz.Floats(fmt::format("W_{}", l), {sizes[l + 1], sizes[l]});
    const std::vector<float> b = npz.Floats(fmt::format("b_{}", l), {sizes[l + 1]});
    network.layers_[l].weight = Eigen::Map<const RowMajorFloats>(w.data(), sizes[l + 1], sizes[l]);
    network.layers_[l].bias = Eigen::Map<const Eigen::VectorXf>(b.data(), sizes[l + 1]);
  }
  const std::string extra = fmt::format("W_{}", arch.num_layers());
  if (npz.Has(extra)) {
    npz.Fail(extra, fmt::format("unexpected key: the architecture (encoder_widths, latent_size, "
                                "decoder_widths) has {} layers, W_0 to W_{}",
                                arch.num_layers(), arch.num_layers() - 1));
  }
  network.UpdateRowScale();
  return network;
}

}  // namespace footscan
