// The deformer training set file (.npz, format "footscan-deformer-dataset" version 1; keys in
// docs/deformer-network.md): inputs (N, input_size) and targets (N, 3V) float32 rows, one per
// sample, a group id per sample and the group names.
#include "core/error.h"
#include "fitting/deformer_internal.h"
#include "fitting/deformer_training.h"

#include <fmt/format.h>

#include <cmath>

namespace footscan {

namespace {

constexpr char kDatasetFormat[] = "footscan-deformer-dataset";
constexpr int kDatasetVersion = 1;

std::string JoinLines(const std::vector<std::string>& names) {
  std::string text;
  for (size_t i = 0; i < names.size(); ++i) text += (i == 0 ? "" : "\n") + names[i];
  return text;
}

std::vector<std::string> SplitLines(const std::string& text, size_t expected) {
  std::vector<std::string> lines;
  if (expected == 0) return lines;
  size_t start = 0;
  while (true) {
    const size_t end = text.find('\n', start);
    lines.push_back(text.substr(start, end == std::string::npos ? end : end - start));
    if (end == std::string::npos) break;
    start = end + 1;
  }
  return lines;
}

}  // namespace

void DeformerDataset::Check() const {
  layout.Check();
  const Eigen::Index n = inputs.cols();
  if (inputs.rows() != layout.input_size() || targets.rows() != layout.output_size() ||
      targets.cols() != n || static_cast<Eigen::Index>(groups.size()) != n) {
    throw InvalidArgument(fmt::format(
        "DeformerDataset: inputs {} x {}, targets {} x {}, {} group ids; expected {} x N, "
        "{} x N and N",
        inputs.rows(), n, targets.rows(), targets.cols(), groups.size(), layout.input_size(),
        layout.output_size()));
  }
  for (size_t i = 0; i < groups.size(); ++i) {
    if (groups[i] < 0 || groups[i] >= static_cast<int>(group_names.size())) {
      throw InvalidArgument(
          fmt::format("DeformerDataset: sample {} has group {}, expected an "
                      "index into the {} group names",
                      i, groups[i], group_names.size()));
    }
  }
  for (size_t g = 0; g < group_names.size(); ++g) {
    if (group_names[g].find('\n') != std::string::npos) {
      throw InvalidArgument(fmt::format("DeformerDataset: group name {} contains a newline", g));
    }
  }
  if (!inputs.allFinite() || !targets.allFinite()) {
    throw InvalidArgument("DeformerDataset: inputs or targets contain NaN or infinity");
  }
}

void WriteDeformerDataset(const std::string& path, const DeformerDataset& dataset) {
  using deformer_internal::FloatArray;
  using deformer_internal::Int32Array;
  dataset.Check();
  const int64_t n = dataset.inputs.cols();
  const DeformerLayout& layout = dataset.layout;
  NpzWriter writer;
  writer.Add("format", deformer_internal::StringArray(kDatasetFormat));
  writer.Add("version", Int32Array({1}, {kDatasetVersion}));
  writer.Add("layout", Int32Array({3}, {layout.num_joints, layout.num_shape, layout.num_vertices}));
  // A column-major (rows x N) matrix is the C-order array (N, rows): one row per sample.
  writer.Add("inputs", FloatArray({n, layout.input_size()}, dataset.inputs.data()));
  writer.Add("targets", FloatArray({n, layout.output_size()}, dataset.targets.data()));
  writer.Add("groups",
             Int32Array({n}, std::vector<int32_t>(dataset.groups.begin(), dataset.groups.end())));
  const int32_t num_groups = static_cast<int32_t>(dataset.group_names.size());
  writer.Add("num_groups", Int32Array({1}, {num_groups}));
  writer.Add("group_names", deformer_internal::StringArray(JoinLines(dataset.group_names)));
  writer.Write(path);
}

DeformerDataset ReadDeformerDataset(const std::string& path) {
  const deformer_internal::CheckedNpz npz(path, "deformer dataset");
  npz.CheckFormat(kDatasetFormat, kDatasetVersion);
  DeformerDataset dataset;
  const std::vector<int64_t> counts = npz.Ints("layout", 1, nullptr);
  if (counts.size() != 3 || counts[0] < 1 || counts[1] < 0 || counts[2] < 1 ||
      counts[0] > 1000000 || counts[1] > 1000000 || counts[2] > 1000000) {
    npz.Fail("layout",
             "expected 3 counts (num_joints >= 1, num_shape >= 0, num_vertices >= 1, "
             "each at most 1e6)");
  }
  dataset.layout = {static_cast<int>(counts[0]), static_cast<int>(counts[1]),
                    static_cast<int>(counts[2])};
  std::vector<int64_t> shape;
  const std::vector<int64_t> groups = npz.Ints("groups", 1, &shape);
  const int64_t n = shape[0];
  const int64_t ni = dataset.layout.input_size(), no = dataset.layout.output_size();
  const std::vector<float> inputs = npz.Floats("inputs", {n, ni});
  const std::vector<float> targets = npz.Floats("targets", {n, no});
  dataset.inputs = Eigen::Map<const Eigen::MatrixXf>(inputs.data(), ni, n);
  dataset.targets = Eigen::Map<const Eigen::MatrixXf>(targets.data(), no, n);

  const std::vector<int64_t> num_groups = npz.Ints("num_groups", 1, nullptr);
  if (num_groups.size() != 1 || num_groups[0] < 0 || num_groups[0] > n) {
    npz.Fail("num_groups", fmt::format("expected one count in [0, {}] (the sample count)", n));
  }
  dataset.group_names = SplitLines(npz.String("group_names"), num_groups[0]);
  if (static_cast<int64_t>(dataset.group_names.size()) != num_groups[0]) {
    npz.Fail("group_names", fmt::format("{} newline-separated names, expected num_groups = {}",
                                        dataset.group_names.size(), num_groups[0]));
  }
  dataset.groups.resize(n);
  for (int64_t i = 0; i < n; ++i) {
    if (groups[i] < 0 || groups[i] >= num_groups[0]) {
      npz.Fail("groups", fmt::format("element {} is {}, expected a group id in [0, {})", i,
                                     groups[i], num_groups[0]));
    }
    dataset.groups[i] = static_cast<int>(groups[i]);
  }
  return dataset;
}

}  // namespace footscan
