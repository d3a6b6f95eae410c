// The Slurm command-line tools as the batch executor uses them: sbatch (submit an array),
// sacct / scontrol (element states), scontrol update (a job's dependency), scancel. Element
// references are "<array job id>_<index>". The parsers are separate for tests.
#pragma once

#include <map>
#include <string>
#include <vector>

namespace footscan {

// Runs a shell command; returns its exit status and stdout+stderr.
struct CommandResult {
  int status = -1;
  std::string output;
};
CommandResult RunShellCommand(const std::string& command);

// sbatch --parsable ARGS SCRIPT; the job id. FailedPrecondition with sbatch's message.
std::string SubmitBatchJob(const std::vector<std::string>& args, const std::string& script);

// Element states ("COMPLETED", "FAILED", "PENDING", ...) of the given array jobs, by element
// reference. Uses sacct, and scontrol where accounting is disabled. Elements Slurm no longer
// knows are absent.
std::map<std::string, std::string> QueryArrayStates(const std::vector<std::string>& array_jobs);

// `sacct -X -n -P -o JobID,State` lines: "12_3|FAILED", "12_[4-6]|PENDING" (expanded),
// "12_7|CANCELLED by 0" (the first word kept).
std::map<std::string, std::string> ParseSacctStates(const std::string& text);
// `scontrol show job -o` lines: ArrayJobId=12 ArrayTaskId=3 ... JobState=FAILED; a pending
// remainder "ArrayTaskId=4-6,8%2" is expanded. Lines of non-array jobs give "<JobId>_0".
std::map<std::string, std::string> ParseScontrolStates(const std::string& text);
// Indices of an array spec "0-3,5,7-8%2" (the throttle dropped).
std::vector<int> ExpandArraySpec(const std::string& spec);
// The compact spec of sorted indices: {0,1,2,5} -> "0-2,5".
std::string ArraySpec(const std::vector<int>& indices);

// True when the state is final and not COMPLETED.
bool IsFailedState(const std::string& state);
bool IsFinalState(const std::string& state);

}  // namespace footscan
