// `footscan model separate FULL.npz --part foot-right|foot-left|hand-right|hand-left|head
//                          [--vertices LIST] [--components B] -o PART.npz`
// Cuts a part model out of a full SUPR model as the paper's section 3.2 defines it
// (fitting/part_model.h, docs/models.md, "Part models"). The part's vertices come from a file (a user
// of the real model has the SUPR-Foot selection) or from the region rule (fitting/part_region.h).
#include <fmt/format.h>

#include <iostream>
#include <memory>
#include <nlohmann/json.hpp>

#include "fitting/part_model.h"
#include "fitting/part_region.h"
#include "fitting/supr_io.h"
#include "tools/cmd_model.h"

namespace footscan {

namespace {
struct SeparateArguments {
  std::string full_file, part = "foot-right", vertices_file, output;
  PartSeparationOptions options;
};
}  // namespace

void SetupModelSeparate(CLI::App& model_app, const GlobalOptions& global) {
  auto args = std::make_shared<SeparateArguments>();
  CLI::App* separate = model_app.add_subcommand(
      "separate", "Cut a part model (SUPR-Foot, hand, head) out of a full SUPR model");
  separate->add_option("full", args->full_file, "Full SUPR model (.npz)")->required();
  separate->add_option("--part", args->part, "foot-right, foot-left, hand-right, hand-left, head")
      ->check(CLI::IsMember({"foot-right", "foot-left", "hand-right", "hand-left", "head"}));
  separate->add_option("--vertices", args->vertices_file,
                       "Vertex list of the part (indices into the full model); "
                       "default: the region rule (vertices skinned below the part's root joint)");
  separate->add_option("--components", args->options.num_shape_coeffs, "Shape components kept");
  separate->add_option("--samples", args->options.num_shape_samples, "Shapes sampled for the PCA");
  separate->add_option("--seed", args->options.seed, "Seed of the shape samples");
  separate->add_option("-o,--output", args->output, "Part model to write (.npz)")->required();
  separate->callback([args, &global] {
    const BodyPart part = ParseBodyPart(args->part);
    std::vector<int> vertices;
    std::string source;
    if (!args->vertices_file.empty()) {  // a bad list fails before the (large) model loads
      vertices = ReadVertexList(args->vertices_file);
      source = args->vertices_file;
    }
    const SuprModel full = LoadSuprModel(args->full_file);
    if (args->vertices_file.empty()) {
      const int root = PartRootJoint(full, part);
      vertices = VerticesSkinnedBelow(full, root);
      source = fmt::format("region rule: vertices skinned below joint {}", root);
    }
    args->options.name = "footscan-" + std::string(BodyPartName(part));
    const PartSeparation result = SeparatePartWithSummary(full, vertices, args->options);
    SaveSuprModel(args->output, result.model);
    const PartSeparationSummary& s = result.summary;
    if (global.json) {
      std::cout << nlohmann::json{{"file", args->output},
                                  {"part", args->part},
                                  {"vertex_source", source},
                                  {"vertices", s.num_part_vertices},
                                  {"faces", s.num_part_faces},
                                  {"joints", s.full_joint_ids},
                                  {"regressor_rms_mm", s.regressor_rms_mm},
                                  {"regressor_max_mm", s.regressor_max_mm},
                                  {"shape_coeffs", result.model.num_shape_coeffs()},
                                  {"shape_variance_kept", s.shape_variance_kept}}
                       .dump(2)
                << "\n";
    } else {
      std::cout << fmt::format(
          "wrote {}: {} vertices, {} faces, {} joints, {} shape coefficients ({:.1f} % of the "
          "sampled variance); joint regressor refit {:.3f} mm RMS, {:.3f} mm max\n"
          "vertices from {}\n{}",
          args->output, s.num_part_vertices, s.num_part_faces, result.model.num_joints(),
          result.model.num_shape_coeffs(), 100 * s.shape_variance_kept, s.regressor_rms_mm,
          s.regressor_max_mm, source, FormatKinematicTree(result.model));
    }
  });
}

}  // namespace footscan
