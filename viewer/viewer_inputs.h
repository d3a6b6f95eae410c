// What `footscan view` shows: a reconstruction folder (docs/formats.md, "Reconstruction
// output"), a fit folder ("Fit output"), the rig file the reconstruction used, and the
// simulator's ground truth when the session is simulated. FindViewerInputs accepts the folder
// layouts the pipeline writes:
//   - a pipeline output folder holding the recon and fit folders (the demo's out/demo: recon/,
//     fit/, foot-session/truth/), found by their files (summary.json of format
//     footscan-recon-summary, fit.json of format footscan-fit), not by their names;
//   - a recon folder or a fit folder itself (the other is found through the paths recorded in
//     fit.json's info.recon).
// The rig comes from the recon summary's "calibration", else the truth's rig.json; the truth from
// the recon summary's "session" (SESSION/truth), else a truth folder beside the others.
#pragma once

#include <filesystem>
#include <string>

namespace footscan {

struct ViewerInputs {
  std::filesystem::path recon_dir;  // "" = no scans (fit only)
  std::filesystem::path fit_dir;    // "" = no fitted meshes (scans only)
  std::filesystem::path rig_file;   // "" = no cameras and plate drawn
  std::filesystem::path truth_dir;  // "" = not simulated (no deformation, no true contact)

  // Throws InvalidArgument when neither a recon nor a fit folder is set, NotFound naming the
  // path when a set folder or file does not exist.
  void Check() const;
  std::string Describe() const;  // one line per input, for the command's summary
};

// Fills the inputs left empty in `given` from `folder` (which may be empty when recon or fit is
// given) and from the paths recorded in the outputs. Throws NotFound saying what it looked for
// when it finds neither a reconstruction nor a fit.
ViewerInputs FindViewerInputs(const std::filesystem::path& folder, ViewerInputs given = {});

// A path as a run recorded it (relative to the working directory of that run): the path itself
// if it exists, else joined to `base` or one of its ancestors; "" when none exists.
std::filesystem::path ResolveRecordedPath(const std::string& recorded,
                                          const std::filesystem::path& base);

}  // namespace footscan
