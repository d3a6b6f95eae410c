// `footscan rig`: validate rig files and project points through them.
//   footscan rig check FILE                      validates FILE and lists its cameras
//   footscan rig project FILE --camera ID X Y Z  the pixel of world point (X, Y, Z) metres in
//                                                camera ID, through the glass where it applies
// Both print JSON with --json. An invalid file is an error (exit 1, the message names the file,
// the field and what was expected); a point that cannot be seen is an answer (exit 0, the
// reason printed, "visible": false in JSON).
#include "calib/rig_io.h"
#include "calib/rig_report.h"
#include "tools/command_registry.h"

#include <CLI/CLI.hpp>

#include <iostream>
#include <memory>
#include <string>
#include <vector>

namespace footscan {
namespace {

struct ProjectArguments {
  std::string file;
  camera_id_t camera_id = 0;
  std::vector<double> point;
};

void SetupRig(CLI::App& app, const GlobalOptions& global) {
  CLI::App* rig = app.add_subcommand("rig", "Validate rig files and project points through them");
  rig->require_subcommand(1);

  auto check_file = std::make_shared<std::string>();
  CLI::App* check = rig->add_subcommand("check", "Validate a rig file and list its cameras");
  check->add_option("file", *check_file, "Rig file (JSON, docs/formats.md)")->required();
  check->callback([check_file, &global] {
    const Rig loaded = ReadRigFile(*check_file);
    if (global.json) {
      std::cout << RigCheckJson(loaded, *check_file).dump(2) << "\n";
    } else {
      std::cout << RigCheckText(loaded, *check_file);
    }
  });

  auto args = std::make_shared<ProjectArguments>();
  CLI::App* project = rig->add_subcommand(
      "project", "Project a world point (metres) into a camera, through the glass if below it");
  project->add_option("file", args->file, "Rig file (JSON)")->required();
  project->add_option("--camera", args->camera_id, "Camera id")->required();
  project
      ->add_option("point", args->point,
                   "World point X Y Z in metres (use -- before "
                   "negative values if needed)")
      ->required()
      ->expected(3);
  project->callback([args, &global] {
    const Rig loaded = ReadRigFile(args->file);
    const PointProjection projection = ProjectPoint(
        loaded, args->camera_id, Eigen::Vector3d(args->point[0], args->point[1], args->point[2]));
    if (global.json) {
      std::cout << PointProjectionJson(projection).dump(2) << "\n";
    } else {
      std::cout << PointProjectionText(projection);
    }
  });
}

const bool kRegistered = RegisterCommand("rig", &SetupRig);

}  // namespace
}  // namespace footscan
