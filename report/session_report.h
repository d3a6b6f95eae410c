// The session report (`footscan report`): one static HTML folder that opens offline (no
// script, no font, no network; plots are inline SVG, pictures PNG beside the page) with what a
// person checking a capture wants to see: the session (cameras, framesets, a contact sheet of
// the first frameset), the calibration report's figures, per-frame reconstruction and fit
// errors over time (against the simulator's truth when given, else the fit residuals), foot
// measurements over time, sole and side renders of the fitted meshes coloured by contact and,
// for fits with a deformation network, by |deformation|, and the time of every stage. Every
// input but one is optional, so a capture-only session gets a report too. The folder layout
// is documented in docs/report.md.
#pragma once

#include <filesystem>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

namespace footscan {

struct SessionReportOptions {
  std::filesystem::path session;        // recorded session folder ("" = none)
  std::filesystem::path recon;          // reconstruction output folder ("" = none)
  std::filesystem::path fit;            // fit output folder ("" = none)
  std::filesystem::path calib_report;   // `footscan calibrate --report` folder ("" = none)
  std::filesystem::path truth;          // simulator truth folder ("" = none)
  std::vector<std::filesystem::path> timings;  // extra JSON timing files (docs/report.md)
  std::string title = "footscan session report";
  int max_render_frames = 4;            // frames rendered (spread over the sequence), >= 0
  double render_pixels_per_mm = 1.5;    // render scale, px per mm, (0, 10]
  bool session_contact_sheet = true;    // thumbnails of the first frameset's images
  double frame_rate_hz = 0.0;           // frame times when no recon gives them (0: the
                                        // session's rig, else 60 Hz), >= 0
  void Check() const;  // throws InvalidArgument naming the field; one input at least
};

struct SessionReportSummary {
  std::filesystem::path folder;
  std::filesystem::path index_html;
  std::vector<std::string> sections;    // headings of the sections written, in order
  std::vector<std::string> images;      // every PNG the page references, relative paths
  int num_plots = 0;                    // inline SVG plots
  int num_recon_frames = 0, num_fit_frames = 0, num_rendered_frames = 0;
  bool evaluated_against_truth = false;
  std::vector<std::string> notes;       // inputs left out and why (e.g. no measurements)
  double seconds = 0.0;

  std::string BriefReport() const;
  nlohmann::json ToJson() const;
};

// Writes REPORT_DIR (created; files inside it are replaced): index.html, report.json (the
// plotted data, machine-readable), images/*.png, calibration/* (copied). Throws NotFound /
// ParseError naming the file for inputs that cannot be read, IoError when writing fails.
SessionReportSummary WriteSessionReport(const SessionReportOptions& options,
                                        const std::filesystem::path& report_dir);

}  // namespace footscan
