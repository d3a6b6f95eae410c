// Test helper: a small recorded session of rendered chessboard views (calib/board.h texture
// warped into each camera by the homography of its true pinhole model, no distortion), written
// with capture/session_writer.h. Cameras are above the glass only; the world is camera 0.
#pragma once

#include <gtest/gtest.h>
#include <opencv2/imgproc.hpp>

#include <cmath>
#include <filesystem>
#include <random>
#include <string>
#include <vector>

#include "calib/board.h"
#include "calib/rig.h"
#include "capture/session_test_util.h"
#include "capture/session_writer.h"

namespace footscan::testing {

inline BoardDefinition SessionTestBoard() {
  BoardDefinition board;
  board.id = "chess-8x6";
  board.type = BoardType::kChessboard;
  board.squares_x = 8;
  board.squares_y = 6;
  board.square_size_m = 0.03;
  board.marker_size_m = 0.015;
  return board;
}

// Two cameras 640 x 480, fx = fy = 600 (cx 320, cy 240), the second 0.12 m to the right of
// the first and turned 8 degrees towards it.
inline Rig SessionTestRig() {
  Rig rig;
  rig.name = "session-test";
  for (int c = 0; c < 2; ++c) {
    RigCamera camera;
    camera.id = static_cast<camera_id_t>(21 + c);
    camera.name = c == 0 ? "left" : "right";
    camera.width = 640;
    camera.height = 480;
    camera.intrinsics.fx = camera.intrinsics.fy = 600.0 + 20.0 * c;
    camera.intrinsics.cx = 319.5 + 4.0 * c;
    camera.intrinsics.cy = 239.5 - 3.0 * c;
    if (c == 1) {
      const Eigen::Quaterniond rotation(Eigen::AngleAxisd(-8.0 * M_PI / 180.0, Eigen::Vector3d::UnitY()));
      camera.cam_from_world = Rigid3d(rotation, -(rotation * Eigen::Vector3d(0.12, 0.0, 0.0)));
    }
    rig.cameras.push_back(camera);
  }
  return rig;
}

// Renders the front face at world_from_board into the camera (grey background 128).
inline cv::Mat RenderBoardView(const RigCamera& camera, const BoardTexture& texture,
                               const Rigid3d& world_from_board) {
  const Rigid3d cam_from_board = camera.cam_from_world * world_from_board;
  const Eigen::Matrix3d r = cam_from_board.rotation.toRotationMatrix();
  Eigen::Matrix3d rt;
  rt << r.col(0), r.col(1), cam_from_board.translation;
  const BrownConradyIntrinsics& k = camera.intrinsics;
  Eigen::Matrix3d intrinsics;
  intrinsics << k.fx, 0, k.cx, 0, k.fy, k.cy, 0, 0, 1;
  const double s = 1.0 / texture.pixels_per_m;
  Eigen::Matrix3d board_from_texture;
  board_from_texture << s, 0, 0.5 * s - texture.margin_m, 0, s, 0.5 * s - texture.margin_m, 0, 0, 1;
  const Eigen::Matrix3d h = intrinsics * rt * board_from_texture;
  cv::Mat homography(3, 3, CV_64F);
  for (int i = 0; i < 3; ++i) {
    for (int j = 0; j < 3; ++j) homography.at<double>(i, j) = h(i, j);
  }
  cv::Mat image;
  cv::warpPerspective(texture.image, image, homography, cv::Size(camera.width, camera.height),
                      cv::INTER_AREA, cv::BORDER_CONSTANT, cv::Scalar(128));
  return image;
}

// Board poses about 0.55 m in front of camera 0, tilted up to 25 degrees, shifted at random.
inline std::vector<Rigid3d> SessionTestPoses(const BoardDefinition& board, int count, uint32_t seed) {
  std::mt19937 random(seed);
  std::uniform_real_distribution<double> unit(-1.0, 1.0);
  std::vector<Rigid3d> poses;
  for (int i = 0; i < count; ++i) {
    const Eigen::Vector3d axis(unit(random), unit(random), 0.3 * unit(random));
    const double angle = (10.0 + 15.0 * std::abs(unit(random))) * M_PI / 180.0;
    const Eigen::Quaterniond rotation(Eigen::AngleAxisd(angle, axis.normalized()));
    const Eigen::Vector3d center_in_board(board.PatternWidth() / 2, board.PatternHeight() / 2, 0.0);
    const Eigen::Vector3d center(0.06 + 0.03 * unit(random), 0.03 * unit(random), 0.55 + 0.05 * unit(random));
    poses.emplace_back(rotation, center - rotation * center_in_board);
  }
  return poses;
}

// Writes the session; `draw_board` false writes plain grey frames (no board anywhere);
// `rig_json` (if not empty) becomes the session's rig.json.
inline void WriteBoardSession(const std::filesystem::path& folder, const Rig& rig,
                              const BoardDefinition& board, const std::vector<Rigid3d>& poses,
                              bool draw_board = true, const std::string& rig_json = "") {
  std::vector<SessionCamera> cameras;
  for (const RigCamera& camera : rig.cameras) {
    cameras.push_back({camera.id, camera.name, "sim:" + camera.name, "top"});
  }
  SessionWriterOptions options;
  options.segment.preallocate_bytes = 1 << 20;
  auto writer = SessionWriter::Create(folder, cameras, options, {{"version", 1}}, rig_json);
  ASSERT_TRUE(writer) << writer.status().ToString();
  const BoardTexture texture = RenderBoardTexture(board, BoardFace::kFront, 60);
  for (size_t f = 0; f < poses.size(); ++f) {
    for (size_t slot = 0; slot < rig.cameras.size(); ++slot) {
      const RigCamera& camera = rig.cameras[slot];
      cv::Mat image = draw_board ? RenderBoardView(camera, texture, poses[f])
                                 : cv::Mat(camera.height, camera.width, CV_8UC1, cv::Scalar(128));
      const RecordMeta meta = PatternMeta(camera.id, f, camera.width, camera.height, camera.width);
      ASSERT_TRUE(image.isContinuous());
      ASSERT_TRUE((*writer)->stream(slot)
                      .Append(meta, std::span<const uint8_t>(image.data, image.total()))
                      .ok());
    }
  }
  FinalizeInput input;
  input.stop_reason = "frame_count";
  ASSERT_TRUE((*writer)->Finalize(input));
}

}  // namespace footscan::testing
