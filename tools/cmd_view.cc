// `footscan view OUT [--recon R] [--fit F] [--rig RIG] [--truth T] [--port N] [--host H]
// [--open-browser auto|yes|no]`: serves the 4D viewer page for a pipeline output (docs/
// viewer.md) on a local HTTP port until Ctrl-C. OUT is a pipeline output folder (the demo's
// out/demo), a reconstruction or a fit; --recon/--fit/--rig/--truth override what is found.
// Prints the URL (or, with --json, one JSON line with it) as soon as the port is bound.
#include <CLI/CLI.hpp>
#include <pthread.h>
#include <signal.h>

#include <cstdlib>
#include <iostream>
#include <memory>
#include <string>

#include "core/error.h"
#include "tools/command_registry.h"
#include "viewer/viewer_server.h"

namespace footscan {
namespace {

struct ViewArgs {
  std::string folder, recon, fit, rig, truth, page_dir;
  ViewerServerOptions server;
  std::string open_browser = "auto";
};

bool ShouldOpenBrowser(const std::string& mode) {
  if (mode == "no") return false;
  if (mode == "yes") return true;
  return std::getenv("DISPLAY") != nullptr || std::getenv("WAYLAND_DISPLAY") != nullptr;
}

void OpenBrowser(const std::string& url) {
  const std::string command = "xdg-open '" + url + "' >/dev/null 2>&1 &";
  if (std::system(command.c_str()) != 0) {
    std::cerr << "footscan view: could not start a browser (xdg-open); open " << url << "\n";
  }
}

// SIGINT and SIGTERM blocked in this thread (and the threads it starts) while alive.
class StopSignals {
 public:
  StopSignals() {
    sigemptyset(&set_);
    sigaddset(&set_, SIGINT);
    sigaddset(&set_, SIGTERM);
    pthread_sigmask(SIG_BLOCK, &set_, &previous_);
  }
  ~StopSignals() { pthread_sigmask(SIG_SETMASK, &previous_, nullptr); }
  StopSignals(const StopSignals&) = delete;
  StopSignals& operator=(const StopSignals&) = delete;
  void Wait() const {
    int signal_number = 0;
    sigwait(&set_, &signal_number);
  }

 private:
  sigset_t set_, previous_;
};

// Serves until SIGINT or SIGTERM: the signals are blocked before any thread starts (threads
// inherit the mask) and taken here with sigwait, so the server stops cleanly. (A Ctrl-C while
// the sequence loads waits until it is loaded.)
void Serve(const ViewArgs& args, const GlobalOptions& global) {
  // Blocked first: the loading below starts TBB workers, which must not take the signal either.
  const StopSignals stop_signals;
  ViewerInputs given{args.recon, args.fit, args.rig, args.truth};
  const ViewerInputs inputs = FindViewerInputs(args.folder, given);
  auto sequence = std::make_shared<const ViewerSequence>(inputs);
  ViewerServerOptions options = args.server;
  options.bundle_dir = args.page_dir.empty() ? DefaultBundleDir() : std::filesystem::path(args.page_dir);
  options.threads = global.threads > 0 ? global.threads : options.threads;

  ViewerServer server(sequence, options);
  server.Start();
  if (global.json) {
    nlohmann::json line = {{"url", server.url()}, {"num_frames", sequence->num_frames()},
                           {"recon", inputs.recon_dir.string()}, {"fit", inputs.fit_dir.string()},
                           {"rig", inputs.rig_file.string()}, {"truth", inputs.truth_dir.string()},
                           {"has_deformation", sequence->has_deformation()}};
    std::cout << line.dump() << std::endl;
  } else {
    std::cout << "footscan view: " << sequence->num_frames() << " frames from\n"
              << inputs.Describe();
    if (!sequence->deformation_note().empty()) {
      std::cout << "  (no deformation colouring: " << sequence->deformation_note() << ")\n";
    }
    std::cout << "Serving the viewer at " << server.url() << " (Ctrl-C stops it)" << std::endl;
  }
  if (ShouldOpenBrowser(args.open_browser)) OpenBrowser(server.url());
  stop_signals.Wait();
  server.Stop();
  if (!global.json) std::cout << "footscan view: stopped" << std::endl;
}

void SetupView(CLI::App& app, const GlobalOptions& global) {
  auto args = std::make_shared<ViewArgs>();
  CLI::App* view = app.add_subcommand(
      "view", "Play a reconstructed and fitted sequence in the browser (local 4D viewer)");
  view->add_option("out", args->folder,
                   "Pipeline output folder (recon + fit, e.g. out/demo), a recon or a fit folder");
  view->add_option("--recon", args->recon, "Reconstruction folder (footscan reconstruct -o)");
  view->add_option("--fit", args->fit, "Fit folder (footscan fit -o)");
  view->add_option("--rig", args->rig, "Rig file for the cameras and the glass plate");
  view->add_option("--truth", args->truth, "Simulator ground truth folder (SESSION/truth)");
  view->add_option("--port", args->server.port, "TCP port (0: any free port)")
      ->check(CLI::Range(0, 65535))->capture_default_str();
  view->add_option("--host", args->server.host, "Address to listen on")->capture_default_str();
  view->add_option("--open-browser", args->open_browser,
                   "Open the page with xdg-open (auto: when there is a display)")
      ->check(CLI::IsMember({"auto", "yes", "no"}))->capture_default_str();
  view->add_option("--page-dir", args->page_dir,
                   "Folder of the bundled page (default: the build's or installed bundle)");
  view->callback([args, &global] {
    if (args->folder.empty() && args->recon.empty() && args->fit.empty()) {
      throw InvalidArgument("footscan view: give a pipeline output folder, or --recon/--fit");
    }
    Serve(*args, global);
  });
}

const bool kRegistered = RegisterCommand("view", &SetupView);

}  // namespace
}  // namespace footscan
