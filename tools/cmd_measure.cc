// `footscan measure MESH [--side right|left]`: standard foot measurements of a mesh standing on
// z = 0 (world frame, z up, metres), defined in docs/measurements.md. Prints a table in
// millimetres, or the measurements in metres as JSON with --json.
#include "core/mesh_io.h"
#include "fitting/foot_measurements.h"
#include "tools/command_registry.h"

#include <CLI/CLI.hpp>

#include <iostream>
#include <memory>
#include <string>

namespace footscan {
namespace {

void SetupMeasure(CLI::App& app, const GlobalOptions& global) {
  auto file = std::make_shared<std::string>();
  auto side = std::make_shared<std::string>("right");
  CLI::App* measure = app.add_subcommand("measure", "Foot measurements of a mesh on z = 0");
  measure->add_option("mesh", *file, "Mesh (.ply, .obj, .stl), metres, world frame")->required();
  measure->add_option("--side", *side, "right or left (which side is medial)")
      ->check(CLI::IsMember({"right", "left"}));
  measure->callback([file, side, &global] {
    const TriMesh mesh = ReadMesh(*file);
    FootMeasurementOptions options;
    options.side = ParseFootSide(*side);
    const FootMeasurements m = MeasureFoot(MeshVertices(mesh), MeshFaces(mesh), options);
    if (global.json) {
      nlohmann::json json = m.ToJson();
      json["mesh"] = *file;
      json["side"] = *side;
      std::cout << json.dump(2) << "\n";
    } else {
      std::cout << *file << " (" << *side << " foot)\n" << m.Table();
    }
  });
}

const bool kRegistered = RegisterCommand("measure", &SetupMeasure);

}  // namespace
}  // namespace footscan
