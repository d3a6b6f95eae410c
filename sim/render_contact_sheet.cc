#include "sim/render_contact_sheet.h"

#include <opencv2/imgproc.hpp>

#include <algorithm>

#include "core/error.h"
#include "core/options.h"

namespace footscan {

Image MakeContactSheet(const FramesetRender& frameset, int columns, double scale) {
  OptionChecker check("MakeContactSheet");
  check.Greater("columns", columns, 0);
  check.InRange("scale", scale, 0.01, 1.0);
  if (frameset.cameras.empty()) throw InvalidArgument("MakeContactSheet: no cameras rendered");
  int tile_width = 0, tile_height = 0;
  for (const CameraRender& camera : frameset.cameras) {
    tile_width = std::max(tile_width, static_cast<int>(camera.image.width() * scale));
    tile_height = std::max(tile_height, static_cast<int>(camera.image.height() * scale));
  }
  constexpr int kGap = 4, kLabel = 18;
  const int count = static_cast<int>(frameset.cameras.size());
  const int rows = (count + columns - 1) / columns;
  const int used_columns = std::min(columns, count);
  Image sheet(ImageFormat{used_columns * (tile_width + kGap) + kGap,
                          rows * (tile_height + kGap + kLabel) + kGap, 1, SampleType::kU8});
  cv::Mat canvas = ToCvMat(sheet);
  canvas.setTo(48);
  for (int i = 0; i < count; ++i) {
    const CameraRender& camera = frameset.cameras[static_cast<size_t>(i)];
    const int x = kGap + (i % columns) * (tile_width + kGap);
    const int y = kGap + (i / columns) * (tile_height + kGap + kLabel);
    cv::Mat tile;
    cv::resize(ToCvMat(camera.image), tile, cv::Size(), scale, scale, cv::INTER_AREA);
    tile.copyTo(canvas(cv::Rect(x, y + kLabel, tile.cols, tile.rows)));
    cv::putText(canvas, std::to_string(camera.camera_id) + " " + camera.camera_name,
                cv::Point(x + 2, y + kLabel - 5), cv::FONT_HERSHEY_SIMPLEX, 0.42,
                cv::Scalar(235), 1, cv::LINE_AA);
  }
  return sheet;
}

}  // namespace footscan
