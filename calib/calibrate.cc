#include "calib/calibrate.h"

#include <opencv2/calib3d.hpp>
#include <opencv2/core/eigen.hpp>

#include <fmt/format.h>

#include <algorithm>
#include <cmath>

#include "calib/plate_crossing.h"
#include "calib/refractive_pnp.h"
#include "calib/view_consensus.h"
#include "calib/view_graph.h"
#include "core/error.h"
#include "core/logging.h"
#include "core/options.h"
#include "core/progress.h"

namespace footscan {
namespace {

// Rigid3d from OpenCV's rotation vector and translation.
Rigid3d FromRvecTvec(const cv::Mat& rvec, const cv::Mat& tvec) {
  Eigen::Vector3d angle_axis;
  Eigen::Vector3d translation;
  for (int i = 0; i < 3; ++i) {
    angle_axis[i] = rvec.at<double>(i);
    translation[i] = tvec.at<double>(i);
  }
  return Rigid3d::FromAngleAxis(angle_axis, translation);
}

struct CameraInit {
  BrownConradyIntrinsics intrinsics;
  double rms_px = 0.0;
  std::vector<ViewGraphEdge> edges;
  std::vector<int> view_indices;  // per edge: its view in CalibrationData::views
};

// Zhang's initialisation on one camera's views, in each face's own frame (z = 0), and the
// per-view poses moved to the board's front frame.
CameraInit InitializeCamera(const CalibrationData& data, int camera_index,
                            const CalibrateOptions& options) {
  const RigCamera& camera = data.cameras[camera_index];
  const std::vector<Eigen::Vector3d> face_corners = BoardCornerPositions(data.board);
  std::vector<std::vector<cv::Point3f>> object_points;
  std::vector<std::vector<cv::Point2f>> image_points;
  std::vector<const CalibrationView*> views;
  for (const CalibrationView& view : data.views) {
    if (view.camera_index != camera_index) continue;
    std::vector<cv::Point3f> object;
    std::vector<cv::Point2f> image;
    for (size_t i = 0; i < view.detection.size(); ++i) {
      const Eigen::Vector3d& corner = face_corners[view.detection.corner_ids[i]];
      object.emplace_back(static_cast<float>(corner.x()), static_cast<float>(corner.y()), 0.0f);
      image.emplace_back(static_cast<float>(view.detection.pixels[i].x()),
                         static_cast<float>(view.detection.pixels[i].y()));
    }
    object_points.push_back(std::move(object));
    image_points.push_back(std::move(image));
    views.push_back(&view);
  }
  if (views.empty()) {
    throw NotFound(fmt::format("calibration: camera \"{}\" has no usable board detection; check "
                               "that the board file matches the printed board and that the "
                               "camera saw it",
                               camera.name));
  }
  cv::Mat camera_matrix = cv::Mat::eye(3, 3, CV_64F);
  cv::Mat distortion = cv::Mat::zeros(5, 1, CV_64F);
  int flags = options.init_fix_k3 ? cv::CALIB_FIX_K3 : 0;
  if (options.use_given_intrinsics && camera.intrinsics.fx > 0.0) {
    const BrownConradyIntrinsics& k = camera.intrinsics;
    camera_matrix.at<double>(0, 0) = k.fx;
    camera_matrix.at<double>(1, 1) = k.fy;
    camera_matrix.at<double>(0, 2) = k.cx;
    camera_matrix.at<double>(1, 2) = k.cy;
    const double coefficients[5] = {k.k1, k.k2, k.p1, k.p2, k.k3};
    for (int i = 0; i < 5; ++i) distortion.at<double>(i) = coefficients[i];
    flags |= cv::CALIB_USE_INTRINSIC_GUESS;
  }
  // Zhang's method on at most init_max_views views spread over the sequence (its dense solve
  // grows with the cube of the views), then every view's pose by PnP with those intrinsics.
  const size_t num_init = std::min<size_t>(views.size(), options.init_max_views);
  std::vector<std::vector<cv::Point3f>> init_object;
  std::vector<std::vector<cv::Point2f>> init_image;
  for (size_t k = 0; k < num_init; ++k) {
    const size_t v = k * views.size() / num_init;
    init_object.push_back(object_points[v]);
    init_image.push_back(image_points[v]);
  }
  std::vector<cv::Mat> rvecs;
  std::vector<cv::Mat> tvecs;
  CameraInit init;
  try {
    init.rms_px = cv::calibrateCamera(init_object, init_image,
                                      cv::Size(camera.width, camera.height), camera_matrix,
                                      distortion, rvecs, tvecs, flags);
    rvecs.resize(views.size());
    tvecs.resize(views.size());
    for (size_t v = 0; v < views.size(); ++v) {
      cv::solvePnP(object_points[v], image_points[v], camera_matrix, distortion, rvecs[v], tvecs[v]);
    }
  } catch (const cv::Exception& error) {
    throw NumericalError(fmt::format("calibration: initial intrinsics of camera \"{}\" failed "
                                     "({} views): {}; add views with the board tilted",
                                     camera.name, views.size(), error.what()));
  }
  init.intrinsics = BrownConradyIntrinsics{
      camera_matrix.at<double>(0, 0), camera_matrix.at<double>(1, 1), camera_matrix.at<double>(0, 2),
      camera_matrix.at<double>(1, 2), distortion.at<double>(0),       distortion.at<double>(1),
      distortion.at<double>(2),       distortion.at<double>(3),       distortion.at<double>(4)};
  const Rigid3d back_from_front =
      data.board.double_sided ? FrontFromBack(data.board).Inverse() : Rigid3d::Identity();
  for (size_t v = 0; v < views.size(); ++v) {
    Rigid3d cam_from_front = FromRvecTvec(rvecs[v], tvecs[v]);
    if (views[v]->detection.face == BoardFace::kBack) cam_from_front = cam_from_front * back_from_front;
    init.edges.push_back({camera_index, views[v]->frame_index, cam_from_front,
                          static_cast<int>(views[v]->detection.size())});
    init.view_indices.push_back(static_cast<int>(views[v] - data.views.data()));
  }
  return init;
}

void CheckData(const CalibrationData& data) {
  data.board.Check();
  if (data.cameras.empty()) throw InvalidArgument("calibration: no cameras");
  if (data.views.empty()) {
    throw NotFound("calibration: the board was not detected in any image; check the board file "
                   "(type, squares, dictionary) against the printed board");
  }
  for (size_t i = 0; i < data.views.size(); ++i) {
    const CalibrationView& view = data.views[i];
    if (view.camera_index < 0 || view.camera_index >= static_cast<int>(data.cameras.size()) ||
        view.frame_index < 0 || view.frame_index >= data.num_frames) {
      throw InvalidArgument(fmt::format("calibration: view {} has camera {} / frame {} out of "
                                        "range", i, view.camera_index, view.frame_index));
    }
  }
}

// The median residual length over every observation (inliers or not): the figure by which
// two solutions of the same observations are compared.
double MedianResidual(const BundleResult& result) {
  std::vector<double> norms;
  for (const Eigen::Vector2d& residual : result.residuals_px) {
    norms.push_back(std::isfinite(residual.x()) ? residual.norm() : 1e9);
  }
  if (norms.empty()) return 0.0;
  std::nth_element(norms.begin(), norms.begin() + norms.size() / 2, norms.end());
  return norms[norms.size() / 2];
}

// Sets the chained cam_from_world and world_from_board of `graph` as the start of `input`, and
// which poses are held under the glass (their chained centre below the plate's middle).
void ApplyViewGraph(const CalibrationData& data, const ViewGraphInitialization& graph,
                    const CalibrateOptions& options, BundleInput* input) {
  for (size_t c = 0; c < input->cameras.size(); ++c) {
    input->cameras[c].cam_from_world = graph.cam_from_world[c];
  }
  input->world_from_board.resize(data.num_frames);
  for (int f = 0; f < data.num_frames; ++f) {
    input->world_from_board[f] = graph.world_from_board[f].value_or(Rigid3d::Identity());
  }
  if (!input->plate || options.world != WorldFrame::kBoardOnGlass) return;
  // Boards held under the glass are seen through the glass from above.
  const Eigen::Vector3d center(0.5 * data.board.PatternWidth(), 0.5 * data.board.PatternHeight(),
                               0.5 * data.board.Thickness());
  input->pose_below_glass.assign(data.num_frames, false);
  for (int f = 0; f < data.num_frames; ++f) {
    input->pose_below_glass[f] = graph.world_from_board[f] && f != input->fixed_pose &&
                                 BelowGlassMiddle(*input->plate, *graph.world_from_board[f] * center);
  }
}

}  // namespace

void CalibrateOptions::Check() const {
  bundle.Check();
  OptionChecker check("CalibrateOptions");
  check.GreaterEqual("world_frame_index", world_frame_index, 0);
  check.InRange("init_fix_k3", init_fix_k3, 0, 1);
  check.GreaterEqual("init_max_views", init_max_views, 3);
  check.GreaterEqual("consensus_rounds", consensus_rounds, 0);
  check.GreaterEqual("glass_init_rounds", glass_init_rounds, 0);
}

CalibrationResult CalibrateRig(const CalibrationData& data, const CalibrateOptions& options,
                               ProgressReporter* progress) {
  options.Check();
  CheckData(data);
  const int num_cameras = static_cast<int>(data.cameras.size());
  CalibrationResult result;
  BundleInput& input = result.input;
  input.board = data.board;
  input.plate = data.plate;
  input.cameras = data.cameras;
  std::vector<ViewGraphEdge> edges;
  std::vector<int> view_of_edge;
  std::vector<std::string> names;
  for (int c = 0; c < num_cameras; ++c) {
    const CameraInit init = InitializeCamera(data, c, options);
    input.cameras[c].intrinsics = init.intrinsics;
    result.init_rms_px += init.rms_px / num_cameras;
    edges.insert(edges.end(), init.edges.begin(), init.edges.end());
    view_of_edge.insert(view_of_edge.end(), init.view_indices.begin(), init.view_indices.end());
    names.push_back(data.cameras[c].name);
    FOOTSCAN_LOG_INFO("calib", "camera {}: initial RMS {:.3f} px over {} views, fx {:.1f}",
                      data.cameras[c].name, init.rms_px, init.edges.size(), init.intrinsics.fx);
    if (progress) progress->Advance();
  }
  ViewGraphRoot root;
  if (options.world == WorldFrame::kBoardOnGlass) {
    const int w = options.world_frame_index;
    const bool seen = std::any_of(edges.begin(), edges.end(),
                                  [w](const ViewGraphEdge& edge) { return edge.pose_index == w; });
    if (w >= data.num_frames || !seen) {
      throw FailedPrecondition(fmt::format(
          "calibration: frame {} must show the board lying on the glass (it defines the world "
          "frame) but no camera detected the board there; pass the right --world-frame",
          w));
    }
    root.pose_index = w;
    root.world_from_board =
        BoardLyingOnGlass(data.board, options.world_board_center_xy, options.world_board_yaw_rad);
    input.fixed_pose = w;
  } else {
    root.camera_index = 0;
    input.fixed_camera = 0;
  }
  ViewGraphInitialization graph =
      InitializeFromViewGraph(num_cameras, data.num_frames, edges, root, names);
  ApplyViewGraph(data, graph, options, &input);
  // The consensus start (below) re-selects among the pinhole poses, scored by pinhole
  // projection, from this chaining: as measured before the refractive refinement existed.
  const std::vector<ViewGraphEdge> pinhole_edges = edges;
  BundleInput pinhole_input = input;
  if (input.plate && options.world == WorldFrame::kBoardOnGlass) {
    // The views through the glass were taken for pinhole views by PnP: refine their poses
    // through the slab (calib/refractive_pnp.h) and chain again, from the pinhole poses each
    // round with the normals and sides of the glass of the last chaining.
    for (int round = 0; round < options.glass_init_rounds; ++round) {
      edges = pinhole_edges;
      const GlassViewRefinement refinement = RefineEdgesThroughGlass(
          data, *input.plate, input.cameras, input.pose_below_glass, view_of_edge, &edges);
      graph = InitializeFromViewGraph(num_cameras, data.num_frames, edges, root, names);
      ApplyViewGraph(data, graph, options, &input);
      FOOTSCAN_LOG_INFO("calib", "views through the glass: {} refined ({} failed), median board "
                                 "shift {:.2f} mm",
                        refinement.num_refined, refinement.num_failed, refinement.median_shift_mm);
    }
  }
  for (const CalibrationView& view : data.views) {
    for (size_t i = 0; i < view.detection.size(); ++i) {
      input.observations.push_back({view.camera_index, view.frame_index, view.detection.face,
                                    view.detection.corner_ids[i], view.detection.pixels[i]});
    }
  }
  pinhole_input.observations = input.observations;
  result.bundle = RunBundleAdjustment(input, options.bundle);
  if (options.consensus_rounds > 0) {
    // A second start from the consensus re-selection of the chained poses
    // (calib/view_consensus.h); the solution with the smaller median residual over all
    // observations is kept (each start alone lands in a wrong minimum on some data sets).
    BundleInput consensus_input = std::move(pinhole_input);
    const ConsensusSummary consensus =
        RefineByConsensus(data, pinhole_edges, options.consensus_rounds, &consensus_input);
    BundleResult second = RunBundleAdjustment(consensus_input, options.bundle);
    const double first_median = MedianResidual(result.bundle);
    const double second_median = MedianResidual(second);
    FOOTSCAN_LOG_INFO("calib", "view consensus: median view error {:.2f} -> {:.2f} px ({} "
                               "replaced); median residual {:.4f} px (chained start) vs {:.4f} px",
                      consensus.initial_median_px, consensus.final_median_px,
                      consensus.num_changed, first_median, second_median);
    if (second_median < first_median) {
      result.bundle = std::move(second);
      input = std::move(consensus_input);
    }
  }
  if (progress) progress->Advance();
  result.rig.cameras = result.bundle.cameras;
  result.rig.plate = result.bundle.plate;
  result.world_from_board = graph.world_from_board;
  for (int f = 0; f < data.num_frames; ++f) {
    if (result.world_from_board[f]) result.world_from_board[f] = result.bundle.world_from_board[f];
  }
  return result;
}

}  // namespace footscan
