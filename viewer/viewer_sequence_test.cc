#include "viewer/viewer_sequence.h"

#include <gtest/gtest.h>
#include <unistd.h>

#include <fstream>

#include "core/error.h"
#include "viewer/viewer_test_util.h"

namespace footscan {
namespace {

namespace fs = std::filesystem;

class ViewerSequenceTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    const fs::path dir = fs::temp_directory_path() /
                         ("footscan_viewer_sequence_" + std::to_string(::getpid()));
    output_ = new viewer_test::PipelineOutput(
        viewer_test::WritePipelineOutput(dir, 3, /*failed_frame=*/2));
  }
  static void TearDownTestSuite() {
    fs::remove_all(output_->dir);
    delete output_;
  }
  static viewer_test::PipelineOutput* output_;
};
viewer_test::PipelineOutput* ViewerSequenceTest::output_ = nullptr;

TEST_F(ViewerSequenceTest, FindsEveryInputFromTheOutputFolderOrFromOneOfItsParts) {
  const ViewerInputs found = FindViewerInputs(output_->dir);
  EXPECT_EQ(found.recon_dir, output_->recon);
  EXPECT_EQ(found.fit_dir, output_->fit);
  EXPECT_TRUE(fs::equivalent(found.truth_dir, output_->truth)) << found.truth_dir;
  EXPECT_TRUE(fs::equivalent(found.rig_file, output_->truth / "rig.json")) << found.rig_file;
  // From the fit folder alone: the recon through fit.json's info, the rest through the recon.
  const ViewerInputs from_fit = FindViewerInputs(output_->fit);
  EXPECT_TRUE(fs::equivalent(from_fit.recon_dir, output_->recon)) << from_fit.recon_dir;
  EXPECT_FALSE(from_fit.truth_dir.empty());
  // Given parts win over found ones.
  ViewerInputs given;
  given.rig_file = output_->truth / "rig.json";
  EXPECT_EQ(FindViewerInputs(output_->recon, given).rig_file, given.rig_file);
}

TEST_F(ViewerSequenceTest, AFolderWithoutOutputsIsNotFoundWithWhatWasLookedFor) {
  const fs::path empty = output_->dir / "empty";
  fs::create_directories(empty);
  try {
    FindViewerInputs(empty);
    FAIL() << "expected NotFound";
  } catch (const NotFound& e) {
    EXPECT_NE(std::string(e.what()).find("footscan reconstruct"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find(empty.string()), std::string::npos) << e.what();
  }
  EXPECT_THROW(FindViewerInputs(output_->dir / "missing"), NotFound);
}

TEST_F(ViewerSequenceTest, SequenceJsonListsFramesStatusesMeasurementsAndTheRig) {
  const ViewerSequence sequence(FindViewerInputs(output_->dir));
  const nlohmann::json& json = sequence.SequenceJson();
  EXPECT_EQ(json["format"], "footscan-viewer-sequence");
  ASSERT_EQ(json["num_frames"], 3);
  ASSERT_EQ(json["frames"].size(), 3u);
  for (int k = 0; k < 2; ++k) {
    const nlohmann::json& frame = json["frames"][k];
    EXPECT_EQ(frame["frameset"], k);
    EXPECT_EQ(frame["recon_status"], "ok");
    EXPECT_EQ(frame["fit_status"], "ok");
    // The simulated feet are 220-300 mm long (docs/foot-model.md).
    const double length = frame["measurements"]["foot_length_m"];
    EXPECT_GT(length, 0.22);
    EXPECT_LT(length, 0.30);
    EXPECT_GT(frame["contact_vertices"].get<int>(), 0);
    EXPECT_LT(frame["residuals"]["scan_to_model_rms_m"].get<double>(), 0.003);
  }
  EXPECT_NEAR(json["frames"][1]["time_s"].get<double>(), 1.0 / 60.0, 1e-12);
  EXPECT_EQ(json["frames"][2]["recon_status"], "failed");
  EXPECT_EQ(json["frames"][2]["recon_error"], "no foreground");
  EXPECT_EQ(json["frames"][2]["fit_status"], "missing");
  EXPECT_EQ(json["rig"]["cameras"].size(), 12u);
  EXPECT_DOUBLE_EQ(json["rig"]["plate"]["thickness_m"].get<double>(), 0.012);
  EXPECT_TRUE(json["has_deformation"].get<bool>()) << json["deformation_note"];
  EXPECT_EQ(json["fit"]["side"], "right");
}

TEST_F(ViewerSequenceTest, FrameHoldsTheScanTheFitWithContactAndTheTruthWithDeformation) {
  const ViewerSequence sequence(FindViewerInputs(output_->dir));
  const FramePayload frame = sequence.Frame(0);
  const TriMesh scan = ReadMesh(output_->recon / "frames" / "000000.ply");
  const PayloadBuffer* scan_positions = frame.Find("scan.positions");
  ASSERT_NE(scan_positions, nullptr);
  ASSERT_EQ(scan_positions->num_values(), 3 * scan.n_vertices());
  const auto& p = std::get<std::vector<float>>(scan_positions->data);
  const VertexMatrix v = MeshVertices(scan);
  for (Eigen::Index i = 0; i < v.rows(); i += 97) {
    EXPECT_NEAR(p[static_cast<size_t>(3 * i + 2)], v(i, 2), 1e-7);  // float32 of metres
  }
  EXPECT_EQ(frame.Find("scan.triangles")->num_values(), 3 * scan.n_faces());

  // The fitted surface (4,151 vertices) with the model's contact vector carried over by the
  // subdivision map: weights in [0, 1], high on the labelled sole, zero beyond the map's
  // support (two rings of the coarse mesh, edges of about 2 cm) above the glass.
  const PayloadBuffer* fit = frame.Find("fit.positions");
  const PayloadBuffer* contact = frame.Find("fit.contact");
  ASSERT_NE(fit, nullptr);
  ASSERT_NE(contact, nullptr);
  const auto& fp = std::get<std::vector<float>>(fit->data);
  const auto& w = std::get<std::vector<float>>(contact->data);
  ASSERT_EQ(w.size(), 4151u);
  const FrameFitRecord record = ReadFrameRecord(FrameRecordPath(output_->fit, 0));
  double labelled = 0;
  int num_labelled = 0;
  for (size_t i = 0; i < w.size(); ++i) {
    EXPECT_GE(w[i], -1e-6f);
    EXPECT_LE(w[i], 1.0f + 1e-6f);
    if (fp[3 * i + 2] > 0.05) {
      EXPECT_EQ(w[i], 0.0f) << "vertex " << i << " 5 cm above the glass";
    }
    if (i < record.contact.size() && record.contact[i]) {
      labelled += w[i];
      ++num_labelled;
    }
  }
  ASSERT_GT(num_labelled, 0);
  EXPECT_GT(labelled / num_labelled, 0.5);

  // The truth's deformation equals the simulator's |deformed - rigid| (float32 PLY: 1e-6 m).
  const PayloadBuffer* deformation = frame.Find("truth.deformation");
  ASSERT_NE(deformation, nullptr);
  const auto& d = std::get<std::vector<float>>(deformation->data);
  const TruthFrameset& truth = output_->truth_data.framesets[0];
  ASSERT_EQ(d.size(), static_cast<size_t>(truth.fine_vertices.rows()));
  double max_error = 0, max_deformation = 0;
  for (size_t i = 0; i < d.size(); ++i) {
    const double expected =
        (truth.fine_vertices.row(static_cast<Eigen::Index>(i)) -
         output_->fine_rigid[0].row(static_cast<Eigen::Index>(i))).norm();
    max_error = std::max(max_error, std::abs(d[i] - expected));
    max_deformation = std::max(max_deformation, expected);
  }
  EXPECT_LT(max_error, 1e-6);
  EXPECT_GT(max_deformation, 0.001);  // the loaded sole is pressed by millimetres
  EXPECT_NEAR(frame.header["truth"]["max_deformation_m"].get<double>(), max_deformation, 1e-6);
  const auto& labels = std::get<std::vector<uint8_t>>(frame.Find("truth.contact")->data);
  EXPECT_EQ(labels, truth.fine_contact);
}

TEST_F(ViewerSequenceTest, FailedFrameHasNoScanAndAFrameOutOfRangeIsNotFound) {
  const ViewerSequence sequence(FindViewerInputs(output_->dir));
  const FramePayload failed = sequence.Frame(2);
  EXPECT_EQ(failed.Find("scan.positions"), nullptr);
  EXPECT_EQ(failed.Find("fit.positions"), nullptr);
  EXPECT_NE(failed.Find("truth.positions"), nullptr);
  EXPECT_THROW(sequence.Frame(3), NotFound);
}

TEST_F(ViewerSequenceTest, ABrokenFitRecordIsAParseErrorNamingTheFile) {
  const fs::path copy = output_->dir / "broken";
  fs::remove_all(copy);
  fs::create_directories(copy);
  fs::copy(output_->fit, copy / "fit", fs::copy_options::recursive);
  fs::copy(output_->recon, copy / "recon", fs::copy_options::recursive);
  std::ofstream(copy / "fit" / "frames" / "000001.json") << R"({"format": "footscan-fit-frame"})";
  ViewerInputs inputs;
  inputs.recon_dir = copy / "recon";
  inputs.fit_dir = copy / "fit";
  try {
    ViewerSequence sequence(inputs);
    FAIL() << "expected ParseError";
  } catch (const ParseError& e) {
    EXPECT_NE(std::string(e.what()).find("000001.json"), std::string::npos) << e.what();
  }
}

}  // namespace
}  // namespace footscan
