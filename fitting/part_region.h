// Which vertices of a full SUPR model make up a body part, when the user has no vertex list of
// their own (docs/models.md, "Part models"): the part is every vertex whose strongest
// skinning joint is the part's root joint or one of its descendants. The roots follow the
// SMPL-X joint order that SUPR extends (right_ankle 8, left_ankle 7, right_wrist 21,
// left_wrist 20, head 15), or the joint names when the file has them.
#pragma once

#include <string>
#include <string_view>
#include <vector>

#include "fitting/supr_model.h"

namespace footscan {

enum class BodyPart { kFootRight, kFootLeft, kHandRight, kHandLeft, kHead };

// "foot-right" -> kFootRight; throws InvalidArgument listing the names.
BodyPart ParseBodyPart(std::string_view name);
std::string_view BodyPartName(BodyPart part);

// The part's root joint in `full`: by name when the model has joint names ("right_ankle", ...),
// else the SMPL-X index. Throws InvalidArgument when the model has too few joints.
int PartRootJoint(const SuprModel& full, BodyPart part);

// Vertices whose largest skinning weight is on `root` or a descendant of it, ascending.
std::vector<int> VerticesSkinnedBelow(const SuprModel& full, int root);

// Reads a vertex list: integers separated by whitespace, commas or newlines ('#' starts a
// comment). Throws ParseError naming the file and the bad token.
std::vector<int> ReadVertexList(const std::string& path);

}  // namespace footscan
