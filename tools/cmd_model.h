// Pieces of `footscan model` that live in their own files.
#pragma once

#include "tools/command_registry.h"

namespace footscan {

// `footscan model separate FULL.npz --part P [--vertices LIST] -o PART.npz` (cmd_model_separate.cc).
void SetupModelSeparate(CLI::App& model_app, const GlobalOptions& global);

}  // namespace footscan
