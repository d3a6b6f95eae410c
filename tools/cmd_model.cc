// `footscan model`: the project's own SUPR-Foot-structured foot model (docs/foot-model.md).
//   footscan model build -o model.npz [--side right|left] [--seed N] [--components K]
//   footscan model info model.npz                 sizes, the joint tree, shape components
//   footscan model pose model.npz -o foot.ply [--betas B1,B2,...] [--pose JOINT=X,Y,Z ...]
//   footscan model export model.npz -o DIR        5 shapes and 5 poses, coarse and smooth
// Meshes are written in the world frame (z up, heel to toe along +x), standing on z = 0,
// unless --frame model; --subdivide N writes the Loop-subdivided companion instead.
#include "core/error.h"
#include "core/mesh_io.h"
#include "fitting/foot_measurements.h"
#include "fitting/foot_model_builder.h"
#include "fitting/subdivision.h"
#include "fitting/supr_forward.h"
#include "fitting/part_model.h"
#include "fitting/supr_io.h"
#include "tools/cmd_model.h"
#include "tools/command_registry.h"

#include <CLI/CLI.hpp>
#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include <filesystem>
#include <functional>
#include <iostream>
#include <memory>
#include <span>
#include <string>
#include <vector>

namespace footscan {
namespace {

struct PoseArguments {
  std::string model_file, output, frame = "world";
  std::vector<double> betas;
  std::vector<std::string> poses;
  int subdivide = 0;
};

int JointIndex(const SuprModel& model, const std::string& name) {
  for (int j = 0; j < model.num_joints(); ++j) {
    if (j < static_cast<int>(model.joint_names.size()) &&
        (model.joint_names[j] == name || model.joint_names[j].ends_with("_" + name))) {
      return j;
    }
  }
  try {
    const int index = std::stoi(name);
    if (index >= 0 && index < model.num_joints()) return index;
  } catch (const std::exception&) {
  }
  throw InvalidArgument(
      fmt::format("--pose: no joint '{}' (use a name from `footscan model info` "
                  "such as ankle or toe1_proximal, or an index 0..{})",
                  name, model.num_joints() - 1));
}

// "ankle=0.3,0,0" -> pose[3j..3j+2].
void ApplyPoseSpec(const SuprModel& model, const std::string& spec, std::vector<double>& pose) {
  const size_t equals = spec.find('=');
  if (equals == std::string::npos) {
    throw InvalidArgument(
        fmt::format("--pose '{}': expected JOINT=X,Y,Z (axis-angle, radians)", spec));
  }
  const int joint = JointIndex(model, spec.substr(0, equals));
  std::vector<double> values;
  std::string rest = spec.substr(equals + 1);
  size_t start = 0;
  while (start <= rest.size()) {
    const size_t comma = rest.find(',', start);
    const std::string item =
        rest.substr(start, comma == std::string::npos ? std::string::npos : comma - start);
    try {
      values.push_back(std::stod(item));
    } catch (const std::exception&) {
      throw InvalidArgument(fmt::format("--pose '{}': '{}' is not a number", spec, item));
    }
    if (comma == std::string::npos) break;
    start = comma + 1;
  }
  if (values.size() != 3) {
    throw InvalidArgument(
        fmt::format("--pose '{}': expected 3 values, got {}", spec, values.size()));
  }
  for (int a = 0; a < 3; ++a) pose[3 * joint + a] = values[a];
}

VertexMatrix Posed(const SuprModel& model, const std::vector<double>& pose,
                   const std::vector<double>& betas) {
  if (static_cast<int>(betas.size()) > model.num_shape_coeffs()) {
    throw InvalidArgument(fmt::format("--betas: {} values, the model has {} shape coefficients",
                                      betas.size(), model.num_shape_coeffs()));
  }
  return SuprForward<double>(model, std::span<const double>(pose), std::span<const double>(betas),
                             std::span<const double>())
      .vertices;
}

void WritePosed(const std::filesystem::path& path, const VertexMatrix& vertices,
                const SuprModel& model, const SubdivisionMap* fine, const std::string& frame) {
  VertexMatrix out = fine != nullptr ? fine->Apply(vertices) : vertices;
  if (frame == "world") out = FootModelToWorld(out);
  WriteMesh(path, MeshFromArrays(out, fine != nullptr ? fine->fine_faces : model.faces));
}

nlohmann::json InfoJson(const SuprModel& model) {
  nlohmann::json joints = nlohmann::json::array();
  for (int j = 0; j < model.num_joints(); ++j) {
    joints.push_back(
        {{"id", j},
         {"name", j < static_cast<int>(model.joint_names.size()) ? model.joint_names[j] : ""},
         {"parent", model.parents[j]}});
  }
  nlohmann::json components = nlohmann::json::array();
  for (int k = 0; k < model.num_shape_coeffs(); ++k) {
    components.push_back(1e3 * model.shapedirs.col(k).norm() / std::sqrt(model.num_vertices()));
  }
  return {{"name", model.name},
          {"vertices", model.num_vertices()},
          {"faces", model.num_faces()},
          {"joints", joints},
          {"shape_coeffs", model.num_shape_coeffs()},
          {"pose_values", 3 * model.num_joints()},
          {"posedirs_nonzeros", (model.posedirs.array() != 0).count()},
          {"weights_nonzeros", (model.weights.array() != 0).count()},
          {"component_rms_mm", components}};
}

std::string InfoText(const SuprModel& model) {
  std::string text = fmt::format(
      "{}: {} vertices, {} faces, {} joints ({} pose values), {} shape "
      "coefficients\n",
      model.name, model.num_vertices(), model.num_faces(), model.num_joints(),
      3 * model.num_joints(), model.num_shape_coeffs());
  text += fmt::format("posedirs non-zeros {}, skinning weights non-zeros {}\njoints:\n",
                      (model.posedirs.array() != 0).count(), (model.weights.array() != 0).count());
  text += FormatKinematicTree(model);
  text += "shape components (RMS vertex displacement of beta_k = 1, mm):\n ";
  for (int k = 0; k < model.num_shape_coeffs(); ++k) {
    text += fmt::format(" {}:{:.2f}", k + 1,
                        1e3 * model.shapedirs.col(k).norm() / std::sqrt(model.num_vertices()));
  }
  return text + "\n";
}

void SetupBuild(CLI::App& model_app, const GlobalOptions& global) {
  auto options = std::make_shared<FootModelBuildOptions>();
  auto output = std::make_shared<std::string>();
  auto side = std::make_shared<std::string>("right");
  CLI::App* build = model_app.add_subcommand("build", "Build the project's own foot model (.npz)");
  build->add_option("-o,--output", *output, "Model file to write (.npz)")->required();
  build->add_option("--side", *side, "right or left")->check(CLI::IsMember({"right", "left"}));
  build->add_option("--seed", options->seed, "Population seed (same seed, same bytes)");
  build->add_option("--components", options->num_components, "Shape components B");
  build->add_option("--population", options->population_size, "Synthetic feet in the PCA");
  build->callback([options, output, side, &global] {
    options->side = ParseFootSide(*side);
    const FootModelBuild result = BuildFootModel(*options);
    const std::filesystem::path parent = std::filesystem::path(*output).parent_path();
    if (!parent.empty()) std::filesystem::create_directories(parent);
    SaveSuprModel(*output, result.model);
    const FootModelBuildSummary& s = result.summary;
    if (global.json) {
      std::cout << nlohmann::json{{"file", *output},
                                  {"name", result.model.name},
                                  {"vertices", s.num_vertices},
                                  {"faces", s.num_faces},
                                  {"joints", s.num_joints},
                                  {"shape_coeffs", s.num_shape_coeffs},
                                  {"population", s.population_size},
                                  {"explained_variance", s.explained_variance},
                                  {"size_correlation", s.size_correlation},
                                  {"width_correlation", s.width_correlation},
                                  {"regressor_rms_error_mm", s.regressor_rms_error_mm},
                                  {"posedirs_nonzeros", s.posedirs_nonzeros},
                                  {"build_seconds", s.build_seconds}}
                       .dump(2)
                << "\n";
    } else {
      std::cout << "wrote " << *output << "\n" << s.BriefReport() << "\n";
    }
  });
}

void SetupInfo(CLI::App& model_app, const GlobalOptions& global) {
  auto file = std::make_shared<std::string>();
  auto tree_only = std::make_shared<bool>(false);
  CLI::App* info = model_app.add_subcommand("info", "Sizes, joint tree and shape components");
  info->add_option("model", *file, "Model file (.npz)")->required();
  info->add_flag("--tree", *tree_only, "Print only the kinematic tree (paper, Figure 3)");
  info->callback([file, tree_only, &global] {
    const SuprModel model = LoadSuprModel(*file);
    if (*tree_only && !global.json) {
      std::cout << FormatKinematicTree(model);
      return;
    }
    std::cout << (global.json ? InfoJson(model).dump(2) + "\n" : InfoText(model));
  });
}

void SetupPose(CLI::App& model_app, const GlobalOptions& global) {
  auto args = std::make_shared<PoseArguments>();
  CLI::App* pose = model_app.add_subcommand("pose", "Evaluate the model and write the mesh");
  pose->add_option("model", args->model_file, "Model file (.npz)")->required();
  pose->add_option("-o,--output", args->output, "Mesh to write (.ply, .obj, .stl)")->required();
  pose->add_option("--betas", args->betas, "Shape coefficients, first first")->delimiter(',');
  pose->add_option("--pose", args->poses, "JOINT=X,Y,Z axis-angle in radians (repeatable)");
  pose->add_option("--subdivide", args->subdivide, "Loop subdivision levels (0-4)");
  pose->add_option("--frame", args->frame, "world (z up, on z = 0) or model")
      ->check(CLI::IsMember({"world", "model"}));
  pose->callback([args, &global] {
    const SuprModel model = LoadSuprModel(args->model_file);
    std::vector<double> theta(3 * model.num_joints(), 0.0);
    for (const std::string& spec : args->poses) ApplyPoseSpec(model, spec, theta);
    const VertexMatrix vertices = Posed(model, theta, args->betas);
    std::unique_ptr<SubdivisionMap> fine;
    if (args->subdivide > 0) {
      fine = std::make_unique<SubdivisionMap>(
          BuildLoopSubdivision(model.faces, model.num_vertices(), args->subdivide));
    }
    WritePosed(args->output, vertices, model, fine.get(), args->frame);
    const int nv = fine ? fine->num_fine_vertices() : model.num_vertices();
    if (global.json) {
      std::cout << nlohmann::json{{"file", args->output}, {"vertices", nv}, {"frame", args->frame}}
                       .dump(2)
                << "\n";
    } else {
      std::cout << fmt::format("wrote {} ({} vertices, {} frame)\n", args->output, nv, args->frame);
    }
  });
}

// The export set: 5 shapes (mean, size -2/+2, breadth -2/+2) in the rest pose and 5 poses of
// the mean shape.
struct ExportItem {
  std::string name;
  std::vector<double> betas;
  std::vector<std::string> poses;
};

std::vector<ExportItem> ExportItems() {
  return {{"shape-mean", {}, {}},
          {"shape-short", {-2.0}, {}},
          {"shape-long", {2.0}, {}},
          {"shape-narrow", {0.0, -2.0}, {}},
          {"shape-wide", {0.0, 2.0}, {}},
          {"pose-dorsiflexed", {}, {"ankle=-0.35,0,0"}},
          {"pose-plantarflexed", {}, {"ankle=0.5,0,0"}},
          {"pose-inverted", {}, {"ankle=0,0,0.3"}},
          {"pose-toes-raised",
           {},
           {"toe1_proximal=-0.6,0,0", "toe2_proximal=-0.5,0,0", "toe3_proximal=-0.5,0,0",
            "toe4_proximal=-0.5,0,0", "toe5_proximal=-0.5,0,0"}},
          {"pose-toes-curled",
           {},
           {"toe1_proximal=0.4,0,0", "toe1_distal=0.5,0,0", "toe2_proximal=0.4,0,0",
            "toe2_distal=0.6,0,0", "toe3_proximal=0.4,0,0", "toe3_distal=0.6,0,0",
            "toe4_proximal=0.4,0,0", "toe4_distal=0.6,0,0", "toe5_proximal=0.4,0,0",
            "toe5_distal=0.6,0,0"}}};
}

void SetupExport(CLI::App& model_app, const GlobalOptions& global) {
  auto args = std::make_shared<PoseArguments>();
  args->subdivide = 2;
  auto format = std::make_shared<std::string>("ply");
  CLI::App* out = model_app.add_subcommand("export", "Write meshes of 5 shapes and 5 poses");
  out->add_option("model", args->model_file, "Model file (.npz)")->required();
  out->add_option("-o,--output", args->output, "Directory to write into")->required();
  out->add_option("--subdivide", args->subdivide, "Levels of the smooth companion (0: none)");
  out->add_option("--format", *format, "ply or obj")->check(CLI::IsMember({"ply", "obj"}));
  out->add_option("--frame", args->frame, "world or model")
      ->check(CLI::IsMember({"world", "model"}));
  out->callback([args, format, &global] {
    const SuprModel model = LoadSuprModel(args->model_file);
    std::filesystem::create_directories(args->output);
    std::unique_ptr<SubdivisionMap> fine;
    if (args->subdivide > 0) {
      fine = std::make_unique<SubdivisionMap>(
          BuildLoopSubdivision(model.faces, model.num_vertices(), args->subdivide));
    }
    nlohmann::json files = nlohmann::json::array();
    for (const ExportItem& item : ExportItems()) {
      std::vector<double> theta(3 * model.num_joints(), 0.0);
      for (const std::string& spec : item.poses) ApplyPoseSpec(model, spec, theta);
      std::vector<double> betas = item.betas;
      betas.resize(std::min<size_t>(betas.size(), model.num_shape_coeffs()));
      const VertexMatrix vertices = Posed(model, theta, betas);
      const auto coarse = std::filesystem::path(args->output) / (item.name + "." + *format);
      WritePosed(coarse, vertices, model, nullptr, args->frame);
      files.push_back(coarse.string());
      if (fine) {
        const auto smooth =
            std::filesystem::path(args->output) / (item.name + "-smooth." + *format);
        WritePosed(smooth, vertices, model, fine.get(), args->frame);
        files.push_back(smooth.string());
      }
    }
    if (global.json) {
      std::cout << nlohmann::json{{"directory", args->output}, {"files", files}}.dump(2) << "\n";
    } else {
      std::cout << fmt::format("wrote {} meshes to {}\n", files.size(), args->output);
    }
  });
}

void SetupModel(CLI::App& app, const GlobalOptions& global) {
  CLI::App* model = app.add_subcommand("model", "Build, inspect, pose and export the foot model");
  model->require_subcommand(1);
  SetupBuild(*model, global);
  SetupInfo(*model, global);
  SetupPose(*model, global);
  SetupExport(*model, global);
  SetupModelSeparate(*model, global);
}

const bool kRegistered = RegisterCommand("model", &SetupModel);

}  // namespace
}  // namespace footscan
