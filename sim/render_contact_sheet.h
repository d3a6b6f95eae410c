// A contact sheet of a rendered frameset: every camera's image, downscaled, on a grid with
// its name, as one 8-bit mono image (for docs and quick visual checks).
#pragma once

#include "core/image.h"
#include "sim/render.h"

namespace footscan {

// `columns` tiles per row, each image scaled by `scale` (0, 1]. InvalidArgument if empty.
Image MakeContactSheet(const FramesetRender& frameset, int columns = 4, double scale = 0.25);

}  // namespace footscan
