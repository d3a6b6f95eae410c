#include "pipeline/slurm_commands.h"

#include <fmt/format.h>
#include <sys/wait.h>

#include <cstdio>
#include <regex>
#include <sstream>

#include "core/error.h"
#include "pipeline/slurm_executor.h"

namespace footscan {

CommandResult RunShellCommand(const std::string& command) {
  CommandResult result;
  FILE* pipe = ::popen((command + " 2>&1").c_str(), "r");
  if (pipe == nullptr) return result;
  char buffer[4096];
  size_t n;
  while ((n = std::fread(buffer, 1, sizeof(buffer), pipe)) > 0) result.output.append(buffer, n);
  const int status = ::pclose(pipe);
  result.status = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  return result;
}

std::string SubmitBatchJob(const std::vector<std::string>& args, const std::string& script) {
  std::string command = "sbatch --parsable";
  for (const std::string& arg : args) command += " " + ShellQuote(arg);
  command += " " + ShellQuote(script);
  const CommandResult result = RunShellCommand(command);
  // --parsable prints "<job id>[;<cluster>]".
  static const std::regex kJobId(R"(^\s*(\d+)(;\S+)?\s*$)");
  std::smatch match;
  std::string last_line = result.output;
  while (!last_line.empty() && last_line.back() == '\n') last_line.pop_back();
  last_line = last_line.substr(last_line.find_last_of('\n') + 1);
  if (result.status != 0 || !std::regex_match(last_line, match, kJobId)) {
    throw FailedPrecondition(fmt::format(
        "sbatch failed (exit {}): {}; is Slurm running (sinfo)? In CI: tools/setup-test-env.sh "
        "starts it", result.status, result.output));
  }
  return match[1].str();
}

std::vector<int> ExpandArraySpec(const std::string& spec) {
  std::vector<int> indices;
  const std::string body = spec.substr(0, spec.find('%'));
  std::stringstream parts(body);
  for (std::string part; std::getline(parts, part, ',');) {
    const size_t dash = part.find('-');
    try {
      if (dash == std::string::npos) {
        indices.push_back(std::stoi(part));
      } else {
        const int first = std::stoi(part.substr(0, dash)), last = std::stoi(part.substr(dash + 1));
        for (int i = first; i <= last && i - first < 1000000; ++i) indices.push_back(i);
      }
    } catch (const std::exception&) {
      throw ParseError("slurm", "array spec", "expected indices such as 0-3,5, got \"" + spec + "\"");
    }
  }
  return indices;
}

std::string ArraySpec(const std::vector<int>& indices) {
  std::string spec;
  for (size_t i = 0; i < indices.size();) {
    size_t j = i;
    while (j + 1 < indices.size() && indices[j + 1] == indices[j] + 1) ++j;
    if (!spec.empty()) spec += ",";
    spec += j == i ? std::to_string(indices[i])
                   : fmt::format("{}-{}", indices[i], indices[j]);
    i = j + 1;
  }
  return spec;
}

std::map<std::string, std::string> ParseSacctStates(const std::string& text) {
  std::map<std::string, std::string> states;
  static const std::regex kLine(R"(^(\d+)_(\[?[0-9,\-%]+\]?)\|([A-Z_]+).*$)");
  std::stringstream lines(text);
  for (std::string line; std::getline(lines, line);) {
    std::smatch match;
    if (!std::regex_match(line, match, kLine)) continue;
    std::string spec = match[2].str();
    if (!spec.empty() && spec.front() == '[') spec = spec.substr(1, spec.size() - 2);
    for (int index : ExpandArraySpec(spec)) states[match[1].str() + "_" + std::to_string(index)] = match[3].str();
  }
  return states;
}

std::map<std::string, std::string> ParseScontrolStates(const std::string& text) {
  std::map<std::string, std::string> states;
  static const std::regex kArrayJob(R"((?:^|\s)ArrayJobId=(\d+))");
  static const std::regex kArrayTask(R"((?:^|\s)ArrayTaskId=([0-9,\-%]+))");
  static const std::regex kJobId(R"((?:^|\s)JobId=(\d+))");
  static const std::regex kState(R"((?:^|\s)JobState=([A-Z_]+))");
  std::stringstream lines(text);
  for (std::string line; std::getline(lines, line);) {
    std::smatch state, job, task;
    if (!std::regex_search(line, state, kState)) continue;
    if (std::regex_search(line, job, kArrayJob) && std::regex_search(line, task, kArrayTask)) {
      for (int index : ExpandArraySpec(task[1].str())) {
        states[job[1].str() + "_" + std::to_string(index)] = state[1].str();
      }
    } else if (std::regex_search(line, job, kJobId)) {
      states[job[1].str() + "_0"] = state[1].str();
    }
  }
  return states;
}

std::map<std::string, std::string> QueryArrayStates(const std::vector<std::string>& array_jobs) {
  std::map<std::string, std::string> states;
  if (array_jobs.empty()) return states;
  std::string list;
  for (const std::string& job : array_jobs) list += (list.empty() ? "" : ",") + job;
  const CommandResult sacct = RunShellCommand("sacct -X -n -P -o JobID,State -j " + list);
  if (sacct.status == 0 && sacct.output.find("accounting storage is disabled") == std::string::npos) {
    states = ParseSacctStates(sacct.output);
  }
  // Without accounting (or for jobs sacct has not seen yet): slurmctld's own view.
  for (const std::string& job : array_jobs) {
    const CommandResult scontrol = RunShellCommand("scontrol show job -o " + job);
    if (scontrol.status != 0) continue;
    for (const auto& [ref, state] : ParseScontrolStates(scontrol.output)) {
      if (!states.count(ref) || !IsFinalState(states[ref])) states[ref] = state;
    }
  }
  return states;
}

bool IsFinalState(const std::string& state) {
  return state == "COMPLETED" || IsFailedState(state);
}

bool IsFailedState(const std::string& state) {
  return state == "FAILED" || state == "CANCELLED" || state == "TIMEOUT" ||
         state == "NODE_FAIL" || state == "OUT_OF_MEMORY" || state == "PREEMPTED" ||
         state == "BOOT_FAIL" || state == "DEADLINE" || state == "REVOKED";
}

}  // namespace footscan
