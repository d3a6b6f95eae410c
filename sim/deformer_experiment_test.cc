#include "sim/deformer_experiment.h"

#include <gtest/gtest.h>

#include <iostream>

#include "core/parallel.h"

namespace footscan {
namespace {

// The targets on a small simulated experiment (DeformerExperimentOptions::Small():
// 3 training subjects x 3 motions x 8 frames with lifted frames; tested on 2 other subjects in
// other motions, fitted with and without the network, against the true surface).
TEST(DeformerExperiment, NetworkTrainedOnOtherSubjectsAndMotionsMeetsTheTargets) {
  const DeformerExperimentOptions options = DeformerExperimentOptions::Small();
  const DeformerExperimentResult result = RunDeformerExperiment(options);
  const DeformerEvaluation& eval = result.evaluation;
  std::cout << "dataset: " << result.dataset.ToJson().dump() << "\n"
            << result.training.BriefReport() << "\n"
            << eval.Table();
  ASSERT_GT(eval.frames.size(), 8u);
  ASSERT_GE(eval.num_no_contact_frames, 1);
  // Mean vertex error with the network <= 1.0 mm against the true surface.
  EXPECT_LE(eval.deformer.mean_error_m, 0.0010);
  // At least 40 % less error than linear-only in the contact regions.
  EXPECT_GE(eval.contact_error_reduction, 0.40);
  // Never worse by more than 0.1 mm on frames without contact.
  EXPECT_LE(eval.no_contact_max_increase_m, 0.0001);
}

}  // namespace
}  // namespace footscan
