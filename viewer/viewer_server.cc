#include "viewer/viewer_server.h"

#include <fmt/format.h>
#include <httplib.h>
#include <sys/socket.h>

#include <chrono>
#include <cstdlib>
#include <string>

#include "core/error.h"
#include "core/logging.h"
#include "core/options.h"

namespace footscan {
namespace {

namespace fs = std::filesystem;

bool HasPage(const fs::path& dir) {
  std::error_code ec;
  return !dir.empty() && fs::is_regular_file(dir / "index.html", ec);
}

void SendError(httplib::Response& response, int status, const std::string& message) {
  response.status = status;
  response.set_content(nlohmann::json{{"error", message}}.dump(), "application/json");
}

}  // namespace

void ViewerServerOptions::Check() const {
  OptionChecker check("ViewerServerOptions");
  check.NotEmpty("host", host);
  check.InRange("port", port, 0, 65535);
  check.InRange("threads", threads, 1, 64);
}

fs::path DefaultBundleDir() {
  std::vector<fs::path> candidates;
  if (const char* env = std::getenv("FOOTSCAN_VIEWER_DIR")) candidates.emplace_back(env);
#ifdef FOOTSCAN_VIEWER_BUNDLE_DIR
  candidates.emplace_back(FOOTSCAN_VIEWER_BUNDLE_DIR);
#endif
#ifdef FOOTSCAN_VIEWER_INSTALL_DIR
  candidates.emplace_back(FOOTSCAN_VIEWER_INSTALL_DIR);
#endif
  for (const fs::path& dir : candidates) {
    if (HasPage(dir)) return dir;
  }
  std::string looked;
  for (const fs::path& dir : candidates) looked += "\n  " + dir.string();
  throw NotFound("the viewer page is not built (no index.html in:" + looked +
                 ")\nbuild it with `cmake --build <build dir> --target viewer_bundle` after "
                 "installing its npm packages with `npm ci --prefix viewer/web`");
}

struct ViewerServer::Impl {
  std::shared_ptr<const ViewerSequence> sequence;
  ViewerServerOptions options;
  httplib::Server server;
  std::thread thread;
  int port = -1;
};

ViewerServer::ViewerServer(std::shared_ptr<const ViewerSequence> sequence,
                           ViewerServerOptions options)
    : impl_(std::make_unique<Impl>()) {
  options.Check();
  if (!sequence) throw InvalidArgument("ViewerServer: no sequence");
  if (!HasPage(options.bundle_dir)) {
    throw NotFound(fmt::format("{}: no index.html (the viewer bundle: build the target "
                               "viewer_bundle)", options.bundle_dir.string()));
  }
  impl_->sequence = std::move(sequence);
  impl_->options = std::move(options);
  httplib::Server& server = impl_->server;
  const int threads = impl_->options.threads;
  server.new_task_queue = [threads] { return new httplib::ThreadPool(threads); };
  // SO_REUSEADDR only: httplib's default SO_REUSEPORT would let a second server bind the same
  // port and share its requests instead of failing.
  server.set_socket_options([](socket_t sock) {
    int yes = 1;
    setsockopt(sock, SOL_SOCKET, SO_REUSEADDR, &yes, sizeof(yes));
  });
  const std::shared_ptr<const ViewerSequence>& seq = impl_->sequence;
  server.Get("/api/sequence", [seq](const httplib::Request&, httplib::Response& response) {
    response.set_header("Cache-Control", "no-store");
    response.set_content(seq->SequenceJson().dump(), "application/json");
  });
  server.Get(R"(/api/frame/(\d{1,9}))", [seq](const httplib::Request& request,
                                              httplib::Response& response) {
    response.set_header("Cache-Control", "no-store");
    const size_t index = std::stoul(request.matches[1].str());
    try {
      response.set_content(EncodeFramePayload(seq->Frame(index)), "application/octet-stream");
    } catch (const NotFound& e) {
      SendError(response, 404, e.what());
    } catch (const std::exception& e) {
      FOOTSCAN_LOG_ERROR("viewer", "frame {}: {}", index, e.what());
      SendError(response, 500, e.what());
    }
  });
  server.Get(R"(/api/.*)", [](const httplib::Request& request, httplib::Response& response) {
    SendError(response, 404, "no such API path: " + request.path +
                                 " (expected /api/sequence or /api/frame/N)");
  });
  if (!server.set_mount_point("/", impl_->options.bundle_dir.string())) {
    throw NotFound(impl_->options.bundle_dir.string() + ": cannot serve this folder");
  }
}

ViewerServer::~ViewerServer() { Stop(); }

int ViewerServer::Start() {
  if (impl_->thread.joinable()) throw FailedPrecondition("ViewerServer::Start: already running");
  const ViewerServerOptions& o = impl_->options;
  httplib::Server& server = impl_->server;
  const int port = o.port == 0 ? server.bind_to_any_port(o.host)
                               : (server.bind_to_port(o.host, o.port) ? o.port : -1);
  if (port <= 0) {
    throw IoError(fmt::format("cannot listen on {}:{} (port in use or address not on this "
                              "machine?): pick another with --port", o.host, o.port));
  }
  impl_->port = port;
  impl_->thread = std::thread([&server] { server.listen_after_bind(); });
  // stop() is a no-op before the loop runs: wait for it, so Stop() right after never hangs.
  for (int i = 0; i < 5000 && !server.is_running(); ++i) {
    std::this_thread::sleep_for(std::chrono::milliseconds(1));
  }
  FOOTSCAN_LOG_DEBUG("viewer", "serving {} on {}", o.bundle_dir.string(), url());
  return port;
}

void ViewerServer::Stop() {
  if (!impl_ || !impl_->thread.joinable()) return;
  impl_->server.stop();
  impl_->thread.join();
}

bool ViewerServer::running() const { return impl_->thread.joinable(); }

std::string ViewerServer::url() const {
  const std::string& host = impl_->options.host;
  return fmt::format("http://{}:{}/", host == "0.0.0.0" ? "127.0.0.1" : host, impl_->port);
}

}  // namespace footscan
