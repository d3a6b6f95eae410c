// `footscan sim render -o DIR [--motion rocking] [--time S] [--side right|left] [--seed N]
//                       [--samples-per-axis N] [--cameras ID,...]`
// Renders one frameset of the simulated lab rig (sim/rig_layouts.h): a foot of the project's
// model (sim/subjects.h) in a motion (sim/motions.h), pressed onto the glass by the
// simulator's contact model (sim/contact_deformation.h), seen by every camera through its
// exact model, the cameras under the plate through the glass (sim/render.h). Writes
//   DIR/images/<camera>.png    every camera's 8-bit frame
//   DIR/masks/<camera>.png     foreground masks (ground truth)
//   DIR/contact-sheet.png      all views on one page
//   DIR/truth/                 ground truth (docs/formats.md, "Simulator ground truth")
#include <fmt/format.h>

#include <filesystem>
#include <iostream>
#include <memory>
#include <nlohmann/json.hpp>

#include "core/error.h"
#include "core/image.h"
#include "sim/contact_deformation.h"
#include "sim/ground_truth.h"
#include "sim/motions.h"
#include "sim/render.h"
#include "sim/render_contact_sheet.h"
#include "sim/rig_layouts.h"
#include "sim/subjects.h"
#include "tools/command_registry.h"

namespace footscan {
namespace {

struct RenderArguments {
  std::string output, motion = "rocking", side = "right";
  double time_s = 0.5;
  uint64_t seed = 1;
  int samples_per_axis = 2;
  std::vector<camera_id_t> cameras;
};

void RenderOneFrameset(const RenderArguments& args, const GlobalOptions& global) {
  const std::optional<MotionType> type = ParseMotionType(args.motion);
  if (!type) {
    throw InvalidArgument(fmt::format(
        "--motion '{}': expected quiet_standing, rocking, ankle_flexion, toe_curl or heel_raise",
        args.motion));
  }
  const RigLayout layout = MakeRigLayout();
  SubjectOptions subject_options;
  subject_options.side = ParseFootSide(args.side);
  subject_options.seed = args.seed;
  const Subject subject = MakeSubject(subject_options);
  MotionOptions motion_options;
  motion_options.type = *type;
  motion_options.seed = args.seed;
  motion_options.frame_rate_hz = layout.rig.trigger.frame_rate_hz;
  const MotionFrame motion = EvaluateMotion(motion_options, args.time_s);
  const FootFrame foot = SimulateFootFrame(subject, motion);

  Scene scene;
  SceneMesh mesh;
  mesh.name = "foot";
  mesh.vertices = foot.deformation.fine_vertices;
  mesh.faces = subject.subdivision->fine_faces;
  mesh.albedo = 0.6;
  scene.meshes.push_back(std::move(mesh));
  scene.projectors = layout.projectors;

  RenderOptions render_options;
  render_options.samples_per_axis = args.samples_per_axis;
  render_options.seed = args.seed;
  const FramesetRender render =
      args.cameras.empty() ? RenderFrameset(scene, layout.rig, render_options)
                           : RenderCameras(scene, layout.rig, args.cameras, render_options);

  const std::filesystem::path out(args.output);
  std::filesystem::create_directories(out / "images");
  std::filesystem::create_directories(out / "masks");
  for (const CameraRender& camera : render.cameras) {
    WriteImage(out / "images" / (camera.camera_name + ".png"), camera.image);
    WriteImage(out / "masks" / (camera.camera_name + ".png"), camera.mask);
  }
  WriteImage(out / "contact-sheet.png", MakeContactSheet(render));
  GroundTruth truth;
  truth.rig = layout.rig;
  truth.subject = MakeTruthSubject(subject);
  truth.framesets.push_back(MakeTruthFrameset(0, motion, foot, subject.subdivision->fine_faces));
  WriteGroundTruth(out / "truth", truth);

  size_t contact = 0;
  for (uint8_t c : foot.deformation.coarse_contact) contact += c;
  const double max_displacement_mm =
      1e3 * (foot.deformation.fine_vertices - foot.fine_rigid).rowwise().norm().maxCoeff();
  if (global.json) {
    std::cout << nlohmann::json{{"output", args.output},
                                {"cameras", render.cameras.size()},
                                {"triangles", render.summary.num_triangles},
                                {"primary_rays", render.summary.primary_rays},
                                {"render_seconds", render.summary.render_seconds},
                                {"model_vertices_in_contact", contact},
                                {"max_deformation_mm", max_displacement_mm},
                                {"contact_area_cm2", 1e4 * foot.deformation.contact_area_m2},
                                {"foot_length_mm", 1e3 * subject.foot_length_m}}
                     .dump(2)
              << "\n";
  } else {
    std::cout << fmt::format(
        "rendered {} ({} of {}, t = {:.2f} s): {}\n  {} model vertices on the glass, contact "
        "area {:.1f} cm2, deepest deformation {:.1f} mm\n  wrote {}/images, masks, "
        "contact-sheet.png, truth/\n",
        subject.name, args.motion, layout.rig.name, args.time_s, render.summary.BriefReport(),
        contact, 1e4 * foot.deformation.contact_area_m2, max_displacement_mm, args.output);
  }
}

void SetupSim(CLI::App& app, const GlobalOptions& global) {
  CLI::App* sim = app.add_subcommand("sim", "The simulated rig: render frames with ground truth");
  sim->require_subcommand(1);
  auto args = std::make_shared<RenderArguments>();
  CLI::App* render = sim->add_subcommand(
      "render", "Render one frameset of the lab rig with a foot on the glass, and its truth");
  render->add_option("-o,--output", args->output, "Folder to write")->required();
  render->add_option("--motion", args->motion,
                     "quiet_standing, rocking, ankle_flexion, toe_curl or heel_raise");
  render->add_option("--time", args->time_s, "Time in the motion, seconds")
      ->check(CLI::NonNegativeNumber);
  render->add_option("--side", args->side, "right or left")
      ->check(CLI::IsMember({"right", "left"}));
  render->add_option("--seed", args->seed, "Subject shape, motion jitter, noise");
  render->add_option("--samples-per-axis", args->samples_per_axis,
                     "n x n stratified samples per pixel")
      ->check(CLI::Range(1, 8));
  render->add_option("--cameras", args->cameras, "Only these camera ids")->delimiter(',');
  render->callback([args, &global] { RenderOneFrameset(*args, global); });
}

const bool kRegistered = RegisterCommand("sim", &SetupSim);

}  // namespace
}  // namespace footscan
