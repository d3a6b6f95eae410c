// `footscan sim render -o DIR [--motion rocking] [--time S] [--side right|left] [--seed N]
//                       [--samples-per-axis N] [--cameras ID,...]`
// Renders one frameset of the simulated lab rig (sim/rig_layouts.h): a foot of the project's
// model (sim/subjects.h) in a motion (sim/motions.h), pressed onto the glass by the
// simulator's contact model (sim/contact_deformation.h), seen by every camera through its
// exact model, the cameras under the plate through the glass (sim/render.h). Writes
//   DIR/images/<camera>.png    every camera's 8-bit frame
//   DIR/masks/<camera>.png     foreground masks (ground truth)
//   DIR/contact-sheet.png      all views on one page
//   DIR/deformation-heatmap.png  the contact deformation on the sole, seen from below
//   DIR/truth/                 ground truth (docs/formats.md, "Simulator ground truth")
//
// `footscan sim record SCENE -o SESSION [--frames N] [--samples-per-axis N] [--seed N]
//                       [--no-noise] [--no-masks]`
// Renders a scene file (docs/formats.md, "Simulated sessions and scene files") through the sim
// camera backend and the capture recorder into a normal session, with SESSION/truth/ beside it
// (sim/sim_record.h). Stops early on SIGINT (the session is still finalized).
//
// `footscan sim serve SCENE [--first-address 127.0.0.2] [--capture-config FILE] [--no-loop]`
// Renders the scene, then hosts every camera as an Aravis fake GigE Vision camera on its own
// loopback address (sim/sim_serve.h) until SIGINT; --capture-config writes a capture
// configuration (and the rig beside it) that records them with `footscan capture`.
#include <fmt/format.h>

#include <atomic>
#include <chrono>
#include <csignal>
#include <filesystem>
#include <thread>
#include <iostream>
#include <memory>
#include <nlohmann/json.hpp>

#include "core/error.h"
#include "core/image.h"
#include "calib/rig_io.h"
#include "core/json_io.h"
#include "sim/contact_deformation.h"
#include "sim/deformation_heatmap.h"
#include "sim/ground_truth.h"
#include "sim/motions.h"
#include "sim/render.h"
#include "sim/render_contact_sheet.h"
#include "sim/rig_layouts.h"
#include "sim/sim_record_scene.h"
#include "sim/sim_record.h"
#include "sim/sim_scene_file.h"
#include "sim/sim_serve.h"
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
  scene.meshes.push_back(MakeFootSceneMesh(subject, foot));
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
  WriteImage(out / "deformation-heatmap.png",
             MakeDeformationHeatmap(foot.fine_rigid, foot.deformation.fine_vertices,
                                    subject.subdivision->fine_faces, foot.deformation.fine_contact)
                 .image);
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
        "contact-sheet.png, deformation-heatmap.png, truth/\n",
        subject.name, args.motion, layout.rig.name, args.time_s, render.summary.BriefReport(),
        contact, 1e4 * foot.deformation.contact_area_m2, max_displacement_mm, args.output);
  }
}

struct SceneArguments {
  std::string scene;
  std::optional<int> frames, samples_per_axis;
  std::optional<uint64_t> seed;
  bool no_noise = false;
};

// The scene file with the command line's overrides (applied to the document, so that errors
// name the field).
SimScene LoadScene(const SceneArguments& args) {
  nlohmann::json doc = ReadJsonFile(args.scene);
  if (args.frames) {
    if (doc.value("kind", "") == "calibration") {
      doc["calibration"]["max_framesets"] = *args.frames;
    } else {
      doc["motion"].erase("duration_s");
      doc["motion"]["frames"] = *args.frames;
    }
  }
  if (args.samples_per_axis) doc["render"]["samples_per_axis"] = *args.samples_per_axis;
  if (args.seed) doc["render"]["seed"] = *args.seed;
  if (args.no_noise) doc["render"]["noise"] = false;
  return ParseSimScene(doc, args.scene);
}

void AddSceneOptions(CLI::App* command, SceneArguments& args) {
  command->add_option("SCENE", args.scene, "Scene file (footscan-sim-scene JSON)")
      ->required()
      ->check(CLI::ExistingFile);
  command->add_option("--frames", args.frames, "Framesets to render (calibration: first poses)")
      ->check(CLI::PositiveNumber);
  command->add_option("--samples-per-axis", args.samples_per_axis,
                      "n x n stratified samples per pixel")
      ->check(CLI::Range(1, 8));
  command->add_option("--seed", args.seed, "Render seed (sampling jitter and sensor noise)");
  command->add_flag("--no-noise", args.no_noise, "No shot or read noise");
}

std::atomic<bool> g_sim_stop{false};
extern "C" void OnSimStopSignal(int) { g_sim_stop.store(true); }

struct RecordArguments {
  SceneArguments scene;
  std::string output;
  bool no_masks = false;
};

void RecordScene(const RecordArguments& args, const GlobalOptions& global) {
  const SimScene scene = LoadScene(args.scene);
  SimRecordOptions options;
  options.write_masks = !args.no_masks;
  options.progress = global.quiet ? ProgressReporter::Mode::kNever : ProgressReporter::Mode::kAuto;
  g_sim_stop.store(false);
  options.stop_flag = &g_sim_stop;
  auto previous_int = std::signal(SIGINT, OnSimStopSignal);
  auto previous_term = std::signal(SIGTERM, OnSimStopSignal);
  SimRecordSummary summary;
  try {
    summary = RecordSimSession(scene, args.output, options);
  } catch (...) {
    std::signal(SIGINT, previous_int);
    std::signal(SIGTERM, previous_term);
    throw;
  }
  std::signal(SIGINT, previous_int);
  std::signal(SIGTERM, previous_term);
  if (global.json) {
    std::cout << summary.ToJson().dump(2) << "\n";
  } else {
    std::cout << summary.BriefReport() << "\n";
  }
}

struct ServeArguments {
  SceneArguments scene;
  std::string first_address = "127.0.0.2";
  std::string capture_config;
  bool no_loop = false;
};

// Writes FILE (capture configuration) and FILE's stem + "-rig.json" beside it.
void WriteServedCaptureConfig(const SimServer& server, const std::filesystem::path& file) {
  const std::filesystem::path rig_file =
      file.parent_path() / (file.stem().string() + "-rig.json");
  WriteRigFile(rig_file, server.rig());
  nlohmann::json config = server.CaptureConfigJson(
      "session", std::min(5.0, server.rig().trigger.frame_rate_hz), 0);
  config["rig"] = rig_file.filename().string();
  config["duration_s"] = 10.0;
  WriteJsonFileAtomic(file, config);
}

void ServeScene(const ServeArguments& args, const GlobalOptions& global) {
  const SimScene scene = LoadScene(args.scene);
  SimServeOptions options;
  options.first_address = args.first_address;
  options.loop = !args.no_loop;
  options.progress = global.quiet ? ProgressReporter::Mode::kNever : ProgressReporter::Mode::kAuto;
  const SimServer server(scene, options);
  if (!args.capture_config.empty()) WriteServedCaptureConfig(server, args.capture_config);
  nlohmann::json cameras = nlohmann::json::array();
  std::string table;
  for (const ServedCamera& c : server.cameras()) {
    cameras.push_back({{"name", c.name}, {"id", c.camera_id}, {"uri", c.uri},
                       {"serial", c.serial}, {"width", c.width}, {"height", c.height}});
    table += fmt::format("  {:<16} id {:<3} {:<20} serial {:<10} {}x{}\n", c.name, c.camera_id,
                         c.uri, c.serial, c.width, c.height);
  }
  if (global.json) {
    std::cout << nlohmann::json{{"scene", scene.name}, {"framesets", server.num_framesets()},
                                {"cameras", cameras}}.dump(2)
              << std::endl;
  } else {
    std::cout << fmt::format("serving scene \"{}\" ({} framesets{}) as GigE Vision cameras; "
                             "Ctrl-C stops\n{}", scene.name, server.num_framesets(),
                             options.loop ? ", looping" : "", table)
              << std::flush;
  }
  g_sim_stop.store(false);
  auto previous_int = std::signal(SIGINT, OnSimStopSignal);
  auto previous_term = std::signal(SIGTERM, OnSimStopSignal);
  while (!g_sim_stop.load()) std::this_thread::sleep_for(std::chrono::milliseconds(100));
  std::signal(SIGINT, previous_int);
  std::signal(SIGTERM, previous_term);
  uint64_t served = 0;
  for (size_t i = 0; i < server.cameras().size(); ++i) served += server.frames_served(i);
  if (!global.json) std::cout << fmt::format("stopped; {} frames served\n", served);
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

  auto record_args = std::make_shared<RecordArguments>();
  CLI::App* record = sim->add_subcommand(
      "record", "Render a scene file into a recorded session (sim cameras, the capture "
                "recorder), with the ground truth in SESSION/truth");
  AddSceneOptions(record, record_args->scene);
  record->add_option("-o,--output", record_args->output, "Session folder to create")->required();
  record->add_flag("--no-masks", record_args->no_masks, "Do not write the truth masks");
  record->callback([record_args, &global] { RecordScene(*record_args, global); });

  auto serve_args = std::make_shared<ServeArguments>();
  CLI::App* serve = sim->add_subcommand(
      "serve", "Render a scene file and serve its cameras as GigE Vision cameras (Aravis fake "
               "cameras, one loopback address each) until Ctrl-C");
  AddSceneOptions(serve, serve_args->scene);
  serve->add_option("--first-address", serve_args->first_address,
                    "IPv4 address of the first camera; the others follow");
  serve->add_option("--capture-config", serve_args->capture_config,
                    "Write a capture configuration recording the served cameras (and its rig)");
  serve->add_flag("--no-loop", serve_args->no_loop, "Black frames after the last frameset");
  serve->callback([serve_args, &global] { ServeScene(*serve_args, global); });
}

const bool kRegistered = RegisterCommand("sim", &SetupSim);

}  // namespace
}  // namespace footscan
