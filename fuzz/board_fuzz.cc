// Fuzz target: board files (calib/board.h). Every board loaded is used the way calibration
// uses it: its corner and marker positions on each face.
#include <cstdint>

#include "calib/board.h"
#include "core/error.h"
#include "fuzz/fuzz_util.h"

using namespace footscan;

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::filesystem::path path = fuzz::WriteInput(data, size, "boards.json");
  std::vector<BoardDefinition> boards;
  try {
    boards = LoadBoardFile(path);
  } catch (const Error&) {
    return 0;
  }
  for (const BoardDefinition& board : boards) {
    (void)BoardCornerPositions(board, BoardFace::kFront);
    (void)BoardMarkerPositions(board, BoardFace::kFront);
    if (board.double_sided) {
      (void)BoardCornerPositions(board, BoardFace::kBack);
      (void)BoardMarkerPositions(board, BoardFace::kBack);
      (void)FrontFromBack(board);
    }
  }
  return 0;
}
