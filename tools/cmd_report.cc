// `footscan report -o REPORT_DIR [--session S] [--recon R] [--fit F] [--calib-report DIR]
// [--truth T] [--timings FILE...]`: the session report, one static HTML folder that opens
// offline (report/session_report.h; layout in docs/report.md). Every input is optional, but
// one is needed: a capture-only session gets a report too.
#include <CLI/CLI.hpp>

#include <iostream>
#include <memory>
#include <string>

#include "report/session_report.h"
#include "tools/command_registry.h"

namespace footscan {
namespace {

struct ReportArgs {
  SessionReportOptions options;
  std::string output;
  std::string session, recon, fit, calib_report, truth;
  std::vector<std::string> timings;
  bool no_contact_sheet = false;
};

void SetupReport(CLI::App& app, const GlobalOptions& global) {
  auto args = std::make_shared<ReportArgs>();
  CLI::App* report = app.add_subcommand("report", "Write a session report (static HTML folder, works offline)");
  report->add_option("-o,--output", args->output, "Report folder (created; index.html inside)")->required();
  report->add_option("--session", args->session, "Recorded session folder");
  report->add_option("--recon", args->recon, "Reconstruction output folder (footscan reconstruct -o)");
  report->add_option("--fit", args->fit, "Fit output folder (footscan fit -o)");
  report->add_option("--calib-report", args->calib_report, "Calibration report folder (footscan calibrate --report)");
  report->add_option("--truth", args->truth, "Simulator truth folder: errors against it (sim sessions)");
  report->add_option("--timings", args->timings, "JSON files of stage names and seconds to chart");
  report->add_option("--title", args->options.title, "Page title");
  report->add_option("--render-frames", args->options.max_render_frames,
                     "Frames rendered, spread over the sequence (default 4)");
  report->add_option("--frame-rate", args->options.frame_rate_hz,
                     "Frame rate for frame times without a reconstruction (default: the session's rig, else 60)");
  report->add_flag("--no-contact-sheet", args->no_contact_sheet, "Leave out the thumbnails of the first frameset");
  report->callback([args, &global] {
    SessionReportOptions options = args->options;
    options.session_contact_sheet = !args->no_contact_sheet;
    options.session = args->session;
    options.recon = args->recon;
    options.fit = args->fit;
    options.calib_report = args->calib_report;
    options.truth = args->truth;
    options.timings.assign(args->timings.begin(), args->timings.end());
    const SessionReportSummary summary = WriteSessionReport(options, args->output);
    if (global.json) {
      std::cout << summary.ToJson().dump(2) << "\n";
    } else {
      std::cout << summary.BriefReport();
    }
  });
}

const bool kRegistered = RegisterCommand("report", &SetupReport);

}  // namespace
}  // namespace footscan
