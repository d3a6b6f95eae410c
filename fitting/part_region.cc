#include "fitting/part_region.h"

#include <fmt/format.h>

#include <fstream>
#include <sstream>

#include "core/error.h"
#include "core/file_util.h"

namespace footscan {

namespace {

struct PartInfo {
  BodyPart part;
  const char* name;
  const char* root_joint_name;
  int smplx_root_index;
};

constexpr PartInfo kParts[] = {
    {BodyPart::kFootRight, "foot-right", "right_ankle", 8},
    {BodyPart::kFootLeft, "foot-left", "left_ankle", 7},
    {BodyPart::kHandRight, "hand-right", "right_wrist", 21},
    {BodyPart::kHandLeft, "hand-left", "left_wrist", 20},
    {BodyPart::kHead, "head", "head", 15},
};

const PartInfo& Info(BodyPart part) {
  for (const PartInfo& info : kParts) {
    if (info.part == part) return info;
  }
  throw InvalidArgument("unknown body part");
}

}  // namespace

BodyPart ParseBodyPart(std::string_view name) {
  for (const PartInfo& info : kParts) {
    if (name == info.name) return info.part;
  }
  throw InvalidArgument(fmt::format(
      "--part '{}': expected foot-right, foot-left, hand-right, hand-left or head", name));
}

std::string_view BodyPartName(BodyPart part) { return Info(part).name; }

int PartRootJoint(const SuprModel& full, BodyPart part) {
  const PartInfo& info = Info(part);
  for (size_t j = 0; j < full.joint_names.size(); ++j) {
    if (full.joint_names[j] == info.root_joint_name) return static_cast<int>(j);
  }
  if (info.smplx_root_index >= full.num_joints()) {
    throw InvalidArgument(fmt::format(
        "{}: the model has {} joints and no joint named '{}'; the region rule needs a full "
        "SUPR/SMPL-X body (joint {} is the {}); pass --vertices FILE instead",
        full.name, full.num_joints(), info.root_joint_name, info.smplx_root_index,
        info.root_joint_name));
  }
  return info.smplx_root_index;
}

std::vector<int> VerticesSkinnedBelow(const SuprModel& full, int root) {
  std::vector<bool> below(full.num_joints(), false);
  for (int j = 0; j < full.num_joints(); ++j) {  // parents precede children
    below[j] = j == root || (full.parents[j] >= 0 && below[full.parents[j]]);
  }
  std::vector<int> vertices;
  for (int v = 0; v < full.num_vertices(); ++v) {
    Eigen::Index strongest = 0;
    full.weights.row(v).maxCoeff(&strongest);
    if (below[strongest]) vertices.push_back(v);
  }
  return vertices;
}

std::vector<int> ReadVertexList(const std::string& path) {
  std::istringstream text(ReadFileToString(path));
  std::vector<int> vertices;
  std::string line;
  for (int line_number = 1; std::getline(text, line); ++line_number) {
    line = line.substr(0, line.find('#'));
    for (char& c : line) c = c == ',' ? ' ' : c;
    std::istringstream tokens(line);
    std::string token;
    while (tokens >> token) {
      size_t used = 0;
      int value = -1;
      try {
        value = std::stoi(token, &used);
      } catch (const std::exception&) {
        used = 0;
      }
      if (used != token.size() || value < 0) {
        throw ParseError(path, fmt::format("line {}", line_number),
                         fmt::format("expected a non-negative vertex index, got '{}'", token));
      }
      vertices.push_back(value);
    }
  }
  if (vertices.empty()) throw ParseError(path, "", "expected at least one vertex index");
  return vertices;
}

}  // namespace footscan
