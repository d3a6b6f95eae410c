// `footscan devices`: every camera of every backend (URI, vendor, model, serial, sensor size,
// pixel formats, trigger modes and lines) and every trigger source, as a table or as JSON.
#include <fmt/format.h>

#include <iostream>
#include <memory>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "core/error.h"
#include "drivers/camera_manager.h"
#include "tools/command_registry.h"

namespace footscan {
namespace {

struct DevicesOptions {
  int sim_cameras = 0;     // test-pattern sim cameras to add (sim:cam0 ...)
  bool aravis = true;      // enumerate GigE Vision / USB3 Vision cameras
};

std::vector<std::string> FormatNames(const std::vector<PixelFormat>& formats) {
  std::vector<std::string> names;
  for (PixelFormat f : formats) names.emplace_back(PixelFormatName(f));
  return names;
}

std::vector<std::string> ModeNames(const std::vector<TriggerMode>& modes) {
  std::vector<std::string> names;
  for (TriggerMode m : modes) names.emplace_back(TriggerModeName(m));
  return names;
}

nlohmann::json ToJson(const DeviceList& devices) {
  nlohmann::json cameras = nlohmann::json::array();
  for (const CameraInfo& c : devices.cameras) {
    cameras.push_back({{"uri", c.uri}, {"backend", c.backend}, {"transport", c.transport},
                       {"vendor", c.vendor}, {"model", c.model}, {"serial", c.serial},
                       {"address", c.address}, {"sensor_width", c.sensor_width},
                       {"sensor_height", c.sensor_height},
                       {"pixel_formats", FormatNames(c.pixel_formats)},
                       {"trigger_modes", ModeNames(c.trigger_modes)},
                       {"trigger_lines", c.trigger_lines}, {"ptp_capable", c.ptp_capable}});
  }
  nlohmann::json triggers = nlohmann::json::array();
  for (const TriggerSourceInfo& t : devices.trigger_sources) {
    triggers.push_back({{"uri", t.uri}, {"backend", t.backend}, {"vendor", t.vendor},
                        {"model", t.model}, {"serial", t.serial}, {"outputs", t.outputs},
                        {"max_rate_hz", t.max_rate_hz}});
  }
  nlohmann::json errors = nlohmann::json::array();
  for (const Status& s : devices.errors) errors.push_back(s.ToString());
  return {{"cameras", cameras}, {"trigger_sources", triggers}, {"errors", errors}};
}

void PrintTable(const DeviceList& devices) {
  std::cout << fmt::format("{} camera(s)\n", devices.cameras.size());
  for (const CameraInfo& c : devices.cameras) {
    std::cout << fmt::format("  {:<36} {} {} (serial {}), {}{}\n", c.uri, c.vendor, c.model,
                             c.serial, c.transport, c.address.empty() ? "" : " " + c.address);
    std::cout << fmt::format("      sensor {}x{}, formats {}, triggers {}{}{}\n", c.sensor_width,
                             c.sensor_height, fmt::join(FormatNames(c.pixel_formats), "/"),
                             fmt::join(ModeNames(c.trigger_modes), "/"),
                             c.trigger_lines.empty()
                                 ? ""
                                 : fmt::format(" (lines {})", fmt::join(c.trigger_lines, ", ")),
                             c.ptp_capable ? ", PTP" : "");
  }
  std::cout << fmt::format("{} trigger source(s)\n", devices.trigger_sources.size());
  for (const TriggerSourceInfo& t : devices.trigger_sources) {
    std::cout << fmt::format("  {:<36} {} {}, outputs {}, up to {} Hz\n", t.uri, t.vendor,
                             t.model, fmt::join(t.outputs, ", "), t.max_rate_hz);
  }
  for (const Status& s : devices.errors) {
    std::cout << fmt::format("warning: {}\n", s.ToString());
  }
}

void SetupDevices(CLI::App& app, const GlobalOptions& global) {
  auto options = std::make_shared<DevicesOptions>();
  CLI::App* devices = app.add_subcommand(
      "devices", "List cameras (Aravis GigE/USB3 Vision, sim) and trigger sources");
  devices->add_option("--sim", options->sim_cameras,
                      "Add this many test-pattern sim cameras (sim:cam0, sim:cam1, ...)")
      ->check(CLI::Range(0, 64));
  devices->add_flag("!--no-aravis", options->aravis, "Skip GigE Vision / USB3 Vision discovery");
  devices->callback([options, &global] {
    DefaultBackendOptions backends;
    backends.aravis = options->aravis;
    for (int i = 0; i < options->sim_cameras; ++i) {
      SimCameraSpec spec;
      spec.name = fmt::format("cam{}", i);
      backends.sim_cameras.push_back(spec);
    }
    CameraManager manager = CameraManager::CreateDefault(backends);
    DeviceList list = manager.ListDevices();
    if (global.json) {
      std::cout << ToJson(list).dump(2) << "\n";
    } else {
      PrintTable(list);
    }
  });
}

const bool kRegistered = RegisterCommand("devices", &SetupDevices);

}  // namespace
}  // namespace footscan
