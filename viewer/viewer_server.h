// The local HTTP server of `footscan view` (cpp-httplib): the viewer page's static files (the
// bundle the build makes with esbuild: index.html, app.js) and the sequence's JSON API
// (docs/viewer.md):
//   GET /api/sequence   ViewerSequence::SequenceJson() (application/json)
//   GET /api/frame/N    ViewerSequence::Frame(N), binary (viewer/frame_payload.h,
//                       application/octet-stream); 404 with a JSON error for a bad N
//   GET /               index.html; other paths: files of the bundle folder
// Nothing is fetched from elsewhere: the page and three.js are in the bundle. Binds to
// 127.0.0.1 by default (the data stays on the machine).
#pragma once

#include <filesystem>
#include <memory>
#include <string>
#include <thread>

#include "viewer/viewer_sequence.h"

namespace footscan {

struct ViewerServerOptions {
  std::string host = "127.0.0.1";    // address to bind (0.0.0.0: every interface)
  int port = 8080;                   // TCP port, [0, 65535] (0: any free port)
  std::filesystem::path bundle_dir;  // folder with index.html and app.js (DefaultBundleDir())
  int threads = 4;                   // request threads, [1, 64]

  void Check() const;  // throws InvalidArgument naming the field
};

// Where the page's files are: $FOOTSCAN_VIEWER_DIR if set, else the build tree's bundle
// (build/<tree>/viewer, compiled in), else the installed share/footscan/viewer. Throws NotFound
// saying how to build the bundle when none has index.html.
std::filesystem::path DefaultBundleDir();

class ViewerServer {
 public:
  // Checks the options and that bundle_dir has index.html (NotFound otherwise).
  ViewerServer(std::shared_ptr<const ViewerSequence> sequence, ViewerServerOptions options);
  ~ViewerServer();  // stops the server if it runs
  ViewerServer(const ViewerServer&) = delete;
  ViewerServer& operator=(const ViewerServer&) = delete;

  // Binds the port (IoError naming host and port when it cannot) and serves on a thread of its
  // own; returns the bound port (the free one chosen for port 0).
  int Start();
  void Stop();  // stops serving and joins the thread; safe to call twice
  bool running() const;
  std::string url() const;  // "http://127.0.0.1:8080/"

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace footscan
