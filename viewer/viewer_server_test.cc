#include "viewer/viewer_server.h"

#include <gtest/gtest.h>
#include <httplib.h>
#include <unistd.h>

#include <fstream>

#include "core/error.h"
#include "viewer/viewer_test_util.h"

namespace footscan {
namespace {

namespace fs = std::filesystem;

class ViewerServerTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    const fs::path dir =
        fs::temp_directory_path() / ("footscan_viewer_server_" + std::to_string(::getpid()));
    output_ = new viewer_test::PipelineOutput(viewer_test::WritePipelineOutput(dir, 2));
    fs::create_directories(dir / "page");
    std::ofstream(dir / "page" / "index.html") << "<!doctype html><title>viewer</title>";
    std::ofstream(dir / "page" / "app.js") << "console.log('footscan');\n";
    sequence_ = std::make_shared<const ViewerSequence>(FindViewerInputs(dir));
  }
  static void TearDownTestSuite() {
    fs::remove_all(output_->dir);
    delete output_;
    sequence_.reset();
  }
  static ViewerServerOptions Options() {
    ViewerServerOptions options;
    options.port = 0;
    options.bundle_dir = output_->dir / "page";
    return options;
  }
  static viewer_test::PipelineOutput* output_;
  static std::shared_ptr<const ViewerSequence> sequence_;
};
viewer_test::PipelineOutput* ViewerServerTest::output_ = nullptr;
std::shared_ptr<const ViewerSequence> ViewerServerTest::sequence_;

TEST_F(ViewerServerTest, ServesThePageTheSequenceAndBinaryFrames) {
  ViewerServer server(sequence_, Options());
  const int port = server.Start();
  ASSERT_GT(port, 0);
  EXPECT_EQ(server.url(), "http://127.0.0.1:" + std::to_string(port) + "/");
  httplib::Client client("127.0.0.1", port);

  auto page = client.Get("/");
  ASSERT_TRUE(page);
  EXPECT_EQ(page->status, 200);
  EXPECT_NE(page->body.find("<title>viewer</title>"), std::string::npos);
  auto script = client.Get("/app.js");
  ASSERT_TRUE(script);
  EXPECT_EQ(script->status, 200);
  EXPECT_NE(script->get_header_value("Content-Type").find("javascript"), std::string::npos);

  auto sequence = client.Get("/api/sequence");
  ASSERT_TRUE(sequence);
  EXPECT_EQ(sequence->status, 200);
  EXPECT_EQ(sequence->get_header_value("Content-Type"), "application/json");
  EXPECT_EQ(nlohmann::json::parse(sequence->body), sequence_->SequenceJson());

  auto frame = client.Get("/api/frame/1");
  ASSERT_TRUE(frame);
  EXPECT_EQ(frame->status, 200);
  const FramePayload served = DecodeFramePayload(frame->body, "/api/frame/1");
  const FramePayload direct = sequence_->Frame(1);
  EXPECT_EQ(served.header["frameset"], 1);
  ASSERT_NE(served.Find("scan.positions"), nullptr);
  EXPECT_EQ(std::get<std::vector<float>>(served.Find("scan.positions")->data),
            std::get<std::vector<float>>(direct.Find("scan.positions")->data));
  EXPECT_EQ(served.buffers.size(), direct.buffers.size());

  auto missing = client.Get("/api/frame/2");
  ASSERT_TRUE(missing);
  EXPECT_EQ(missing->status, 404);
  EXPECT_NE(nlohmann::json::parse(missing->body)["error"].get<std::string>().find("frames 0 to 1"),
            std::string::npos) << missing->body;
  auto unknown = client.Get("/api/frames");
  ASSERT_TRUE(unknown);
  EXPECT_EQ(unknown->status, 404);
  auto outside = client.Get("/../viewer_test_util.h");
  ASSERT_TRUE(outside);
  EXPECT_NE(outside->status, 200);

  server.Stop();
  EXPECT_FALSE(server.running());
  httplib::Client after("127.0.0.1", port);
  after.set_connection_timeout(1, 0);
  EXPECT_FALSE(after.Get("/api/sequence"));
  server.Stop();  // twice is fine
}

TEST_F(ViewerServerTest, ABusyPortIsAnIoErrorAndBadOptionsAreNamed) {
  ViewerServer first(sequence_, Options());
  const int port = first.Start();
  ViewerServerOptions same = Options();
  same.port = port;
  ViewerServer second(sequence_, same);
  try {
    second.Start();
    FAIL() << "expected IoError";
  } catch (const IoError& e) {
    EXPECT_NE(std::string(e.what()).find(std::to_string(port)), std::string::npos) << e.what();
  }
  ViewerServerOptions bad = Options();
  bad.port = 70000;
  EXPECT_THROW(ViewerServer(sequence_, bad), InvalidArgument);
  ViewerServerOptions no_page = Options();
  no_page.bundle_dir = output_->dir;
  EXPECT_THROW(ViewerServer(sequence_, no_page), NotFound);
}

}  // namespace
}  // namespace footscan
