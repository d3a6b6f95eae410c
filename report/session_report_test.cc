#include "report/session_report.h"

#include <fmt/format.h>
#include <gtest/gtest.h>
#include <opencv2/imgcodecs.hpp>

#include <regex>
#include <set>

#include "capture/session_test_util.h"
#include "capture/session_writer.h"
#include "core/error.h"
#include "core/file_util.h"
#include "core/image.h"
#include "report/mesh_render.h"
#include "report/report_test_util.h"
#include "report/svg_plot.h"

namespace footscan {
namespace {

namespace fs = std::filesystem;

// The tiny session is fitted once for all tests of this binary (a few seconds).
const testing::TinySession& Tiny() {
  static const testing::TinySession session = testing::MakeTinySession(testing::TestDir("session_report_test"));
  return session;
}

// Every <img src="..."> of the page, which must exist in the folder and decode as a picture.
std::vector<std::string> CheckImages(const fs::path& folder) {
  const std::string html = ReadFileToString(folder / "index.html");
  const std::regex img("<img src=\"([^\"]+)\"");
  std::vector<std::string> sources;
  for (auto it = std::sregex_iterator(html.begin(), html.end(), img); it != std::sregex_iterator(); ++it) {
    const std::string source = (*it)[1];
    sources.push_back(source);
    EXPECT_TRUE(fs::exists(folder / source)) << source;
    const cv::Mat picture = cv::imread((folder / source).string(), cv::IMREAD_UNCHANGED);
    EXPECT_FALSE(picture.empty()) << source << " does not decode";
    EXPECT_GT(picture.cols, 16) << source;
  }
  // Offline: nothing is fetched (the only URL is the SVG namespace, which is not fetched).
  EXPECT_EQ(html.find("<script"), std::string::npos);
  EXPECT_EQ(html.find("<link"), std::string::npos);
  EXPECT_EQ(std::regex_search(html, std::regex("(src|href)=\"(https?:)?//")), false);
  return sources;
}

void WriteCalibrationFolder(const fs::path& dir) {
  fs::create_directories(dir);
  cv::imwrite((dir / "cam1_residuals.png").string(), cv::Mat(40, 60, CV_8UC3, cv::Scalar(10, 200, 10)));
  cv::imwrite((dir / "residual_histogram.png").string(), cv::Mat(30, 50, CV_8UC3, cv::Scalar(200, 10, 10)));
  WriteFileAtomic(dir / "report.html",
                  "<html><body><h1>Calibration report</h1>\n<ul><li>Reprojection RMS: 0.2158 px</li></ul>\n"
                  "<h2>Cameras</h2>\n<table><tr><td>cam1</td><td>0.211</td></tr></table>\n"
                  "<h2>Pictures</h2>\n<img src=\"cam1_residuals.png\"></body></html>\n");
}

TEST(SessionReport, FullReportReferencesOnlyPicturesThatExistAndPlotsErrorsAgainstTheTruth) {
  const testing::TinySession& tiny = Tiny();
  const fs::path calib = tiny.dir / "calib-report";
  WriteCalibrationFolder(calib);
  const fs::path timings = tiny.dir / "timings.json";
  WriteFileAtomic(timings, R"({"pipeline": {"record": 1.5, "reconstruct": 7.25}})");
  SessionReportOptions options;
  options.recon = tiny.recon;
  options.fit = tiny.fit;
  options.truth = tiny.truth;
  options.calib_report = calib;
  options.timings = {timings};
  const fs::path out = tiny.dir / "report";
  const SessionReportSummary summary = WriteSessionReport(options, out);
  std::cout << summary.BriefReport();

  const std::vector<std::string> sources = CheckImages(out);
  EXPECT_EQ(std::set<std::string>(sources.begin(), sources.end()),
            std::set<std::string>(summary.images.begin(), summary.images.end()));
  // 2 calibration pictures; per rendered frame the fit and the scan (no deformation network).
  EXPECT_EQ(summary.num_rendered_frames, 3);
  EXPECT_EQ(summary.images.size(), 2u + 3u * 2u);
  EXPECT_TRUE(summary.evaluated_against_truth);
  EXPECT_EQ(summary.sections, (std::vector<std::string>{"Calibration", "Reconstruction", "Model fit",
                                                        "Foot measurements", "Fitted meshes, contact and deformation",
                                                        "Timings"}));
  // 2 recon truth + 2 recon + 2 fit truth + 2 fit + 4 measurements plots, 3 timing charts.
  EXPECT_EQ(summary.num_plots, 15);
  const std::string html = ReadFileToString(out / "index.html");
  EXPECT_NE(html.find("Reprojection RMS: 0.2158 px"), std::string::npos);  // the calibration summary
  EXPECT_NE(html.find("<h3>Cameras</h3>"), std::string::npos);
  EXPECT_NE(html.find(">pipeline/reconstruct<"), std::string::npos);      // the extra timings

  // report.json holds what is plotted: the fit frames with their measurements and times.
  const nlohmann::json data = ReadJsonFile(out / "report.json");
  EXPECT_EQ(data["format"], "footscan-report");
  ASSERT_EQ(data["fit_frames"].size(), 3u);
  for (size_t k = 0; k < 3; ++k) {
    EXPECT_NEAR(data["fit_frames"][k]["time_s"].get<double>(), tiny.times_s[k], 1e-12);
    const double length = data["fit_frames"][k]["measurements"]["foot_length_m"].get<double>();
    EXPECT_GT(length, 0.20);  // the project's feet are 220 to 300 mm long
    EXPECT_LT(length, 0.31);
    EXPECT_NE(html.find(fmt::format("{:.1f}", length * 1e3)), std::string::npos) << "length in the table";
  }
  // The fit of noisy simulated scans is within a few millimetres of the truth.
  EXPECT_LT(data["fit_eval"]["mean_error_mm"].get<double>(), 3.0);
  EXPECT_EQ(data["timings"]["timings.json"]["pipeline/reconstruct"].get<double>(), 7.25);
  EXPECT_NEAR(data["timings"]["recon"]["depth"].get<double>(), 1.8, 1e-12);  // 3 frames x 0.6 s
  EXPECT_TRUE(fs::exists(out / "calibration" / "report.html"));
}

TEST(SessionReport, DeformationHeatMapsWhenTheFitHasLinearOnlySurfaces) {
  const testing::TinySession& tiny = Tiny();
  const fs::path fit = tiny.dir / "fit-deformer";
  fs::remove_all(fit);
  fs::copy(tiny.fit, fit, fs::copy_options::recursive);
  // A linear-only surface 1 mm above the fitted one: |deformation| = 1 mm at every vertex.
  for (frameset_id_t k = 0; k < 3; ++k) {
    const std::string stem = FrameFileStem(k);
    VertexMatrix v = MeshVertices(ReadMesh(fit / "frames" / (stem + "-surface.ply")));
    const FaceMatrix f = MeshFaces(ReadMesh(fit / "frames" / (stem + "-surface.ply")));
    v.col(2).array() += 0.001;
    WriteMesh(fit / "frames" / (stem + "-linear-surface.ply"), MeshFromArrays(v, f));
  }
  SessionReportOptions options;
  options.fit = fit;
  options.max_render_frames = 2;
  const fs::path out = tiny.dir / "report-deformer";
  const SessionReportSummary summary = WriteSessionReport(options, out);
  CheckImages(out);
  EXPECT_EQ(summary.num_rendered_frames, 2);  // frames 0 and 2 of 3
  EXPECT_EQ(summary.images.size(), 4u);       // fit + deformation per frame, no scan
  const nlohmann::json data = ReadJsonFile(out / "report.json");
  ASSERT_EQ(data["renders"].size(), 2u);
  EXPECT_EQ(data["renders"][0]["frameset"], 0);
  EXPECT_EQ(data["renders"][1]["frameset"], 2);
  for (const auto& render : data["renders"]) {
    EXPECT_NEAR(render["files"]["max_deformation_mm"].get<double>(), 1.0, 1e-3);  // float32 PLY
  }
  EXPECT_FALSE(summary.evaluated_against_truth);
}

TEST(SessionReport, CaptureOnlySessionGetsCamerasAndThumbnails) {
  const fs::path session = testing::TestDir("session_report_capture") / "session";
  fs::remove_all(session.parent_path());
  {
    std::vector<SessionCamera> cameras = {{10, "above-a", "sim:a", "above"}, {11, "below-a", "sim:b", "below"}};
    auto writer = SessionWriter::Create(session, cameras, SessionWriterOptions());
    ASSERT_TRUE(writer) << writer.status().ToString();
    for (frame_id_t f = 0; f < 2; ++f) {
      for (size_t slot = 0; slot < 2; ++slot) {
        const camera_id_t id = cameras[slot].id;
        ASSERT_TRUE((*writer)->stream(slot).Append(testing::PatternMeta(id, f, 64, 48, 64),
                                                   testing::PatternPayload(id, f, 64, 48, 64)).ok());
      }
    }
    ASSERT_TRUE((*writer)->Finalize(FinalizeInput{}));
  }
  SessionReportOptions options;
  options.session = session;
  const fs::path out = session.parent_path() / "report";
  const SessionReportSummary summary = WriteSessionReport(options, out);
  EXPECT_EQ(summary.sections, (std::vector<std::string>{"Session"}));
  EXPECT_EQ(CheckImages(out), (std::vector<std::string>{"images/session-frameset-0.png"}));
  const cv::Mat sheet = cv::imread((out / "images/session-frameset-0.png").string());
  EXPECT_EQ(sheet.cols, 2 * 256);  // two thumbnails side by side
  const std::string html = ReadFileToString(out / "index.html");
  EXPECT_NE(html.find("<td>below-a</td>"), std::string::npos);
  const nlohmann::json data = ReadJsonFile(out / "report.json");
  EXPECT_EQ(data["session"]["framesets"], 2);
}

TEST(SessionReport, MissingInputsAreNamed) {
  SessionReportOptions none;
  EXPECT_THROW(WriteSessionReport(none, testing::TestDir("session_report_none")), InvalidArgument);
  SessionReportOptions missing;
  missing.fit = testing::TestDir("session_report_no_such_fit");
  try {
    WriteSessionReport(missing, testing::TestDir("session_report_missing"));
    FAIL() << "no error for a missing fit folder";
  } catch (const NotFound& error) {
    EXPECT_NE(std::string(error.what()).find("session_report_no_such_fit/fit.json"), std::string::npos) << error.what();
  }
  SessionReportOptions truth_only;
  truth_only.calib_report = "x";
  truth_only.truth = "y";
  EXPECT_THROW(truth_only.Check(), InvalidArgument);
}

TEST(MeshRender, SoleAndSideViewsPlaceAndColourATriangle) {
  // A triangle on the glass (z = 0), 40 mm x 20 mm, facing down; one vertex lifted for the side view.
  VertexMatrix v(3, 3);
  v << 0.0, 0.0, 0.0, 0.04, 0.0, 0.0, 0.0, 0.02, 0.01;
  FaceMatrix f(1, 3);
  f << 0, 2, 1;
  const std::vector<cv::Vec3b> red(3, cv::Vec3b(0, 0, 255));
  MeshRenderOptions options;
  options.pixels_per_mm = 1.0;
  options.margin_px = 5;
  options.ambient = 1.0;  // flat colour: the test checks placement, not shading
  const cv::Mat sole = RenderMesh(v, f, red, MeshView::kSole, options);
  EXPECT_EQ(sole.cols, 40 + 10);
  EXPECT_EQ(sole.rows, 20 + 10);
  EXPECT_EQ(sole.at<cv::Vec3b>(5 + 2, 5 + 2), cv::Vec3b(0, 0, 255));     // near the right angle
  EXPECT_EQ(sole.at<cv::Vec3b>(5 + 18, 5 + 35), cv::Vec3b(255, 255, 255));  // outside the hypotenuse
  const cv::Mat side = RenderMesh(v, f, red, MeshView::kSide, options);
  EXPECT_EQ(side.rows, 10 + 10);  // z range 10 mm
  // z up: the lifted vertex (x = 0, z = 10 mm) is at the top left.
  EXPECT_EQ(side.at<cv::Vec3b>(5 + 2, 5 + 1), cv::Vec3b(0, 0, 255));
  EXPECT_EQ(side.at<cv::Vec3b>(5 + 1, 5 + 30), cv::Vec3b(255, 255, 255));  // above the slope
  EXPECT_THROW(RenderMesh(v, f, std::vector<cv::Vec3b>(2), MeshView::kSole, options), InvalidArgument);
  options.pixels_per_mm = -1;
  EXPECT_THROW(RenderMesh(v, f, red, MeshView::kSole, options), InvalidArgument);
}

TEST(SvgPlot, TicksSeriesAndEscaping) {
  EXPECT_EQ(NiceTicks(0.0, 1.0, 5), (std::vector<double>{0.0, 0.2, 0.4, 0.6000000000000001, 0.8, 1.0}));
  EXPECT_EQ(NiceTicks(3.0, 47.0, 4), (std::vector<double>{10.0, 20.0, 30.0, 40.0}));
  PlotSeries a{"a <b>", {0, 1, 2, 3}, {1, 2, std::nan(""), 4}};
  const std::string svg = LinePlotSvg({a, {"c", {0, 1}, {0, 1}}}, {"T & U", "x", "y", 640, 260, true});
  size_t circles = 0;
  for (size_t at = svg.find("<circle"); at != std::string::npos; at = svg.find("<circle", at + 1)) ++circles;
  EXPECT_EQ(circles, 3u + 2u);  // the NaN point is a gap
  EXPECT_NE(svg.find("a &lt;b&gt;"), std::string::npos);
  EXPECT_NE(svg.find("T &amp; U"), std::string::npos);
  EXPECT_NE(LinePlotSvg({}, {"empty", "", "", 300, 200, false}).find("no data"), std::string::npos);
  const std::string bars = BarChartSvg({{"depth", 2.5}, {"fusion", 1.0}}, "s", {"t", "", "", 400, 120, false});
  EXPECT_NE(bars.find(">2.5 s<"), std::string::npos);
}

}  // namespace
}  // namespace footscan
