// Shared by the batch tests: a tiny simulated session made with the built `footscan sim
// record`, batch plans for it, running the built command as a child process, and the output
// comparison (meshes byte for byte, records without their timing fields).
#pragma once

#include <fcntl.h>
#include <gtest/gtest.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <map>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "core/file_util.h"
#include "core/json_io.h"

namespace footscan::batch_test {

namespace fs = std::filesystem;

inline fs::path Footscan() { return fs::path(FOOTSCAN_BINARY_DIR) / "bin" / "footscan"; }

// Starts footscan with `args` (stdout and stderr to `log`) and extra environment entries.
inline pid_t SpawnChild(const std::vector<std::string>& args, const fs::path& log,
                   const std::vector<std::string>& env = {}) {
  const pid_t pid = ::fork();
  if (pid == 0) {
    for (const std::string& entry : env) ::putenv(const_cast<char*>(entry.c_str()));
    const int fd = ::open(log.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
    ::dup2(fd, 1);
    ::dup2(fd, 2);
    std::vector<char*> argv;
    const std::string exe = Footscan().string();
    argv.push_back(const_cast<char*>(exe.c_str()));
    for (const std::string& a : args) argv.push_back(const_cast<char*>(a.c_str()));
    argv.push_back(nullptr);
    ::execv(exe.c_str(), argv.data());
    ::_exit(127);
  }
  return pid;
}

inline int WaitChild(pid_t pid) {
  int status = 0;
  ::waitpid(pid, &status, 0);
  return WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
}

inline int RunChild(const std::vector<std::string>& args, const fs::path& log,
               const std::vector<std::string>& env = {}) {
  return WaitChild(SpawnChild(args, log, env));
}

inline std::string ReadText(const fs::path& path) {
  std::ifstream in(path, std::ios::binary);
  std::stringstream text;
  text << in.rdbuf();
  return text.str();
}

// A 4-frameset rocking session of the 12-camera lab rig at 320 x 256 px, made once per test
// binary under `dir`.
inline fs::path MakeSession(const fs::path& dir) {
  const fs::path session = dir / "session";
  if (fs::exists(session / "manifest.json")) return session;
  fs::create_directories(dir);
  WriteFileAtomic(dir / "scene.json", R"({
  "format": "footscan-sim-scene", "version": 1, "kind": "foot", "name": "batch-test",
  "rig": {"width": 480, "height": 384},
  "render": {"samples_per_axis": 1, "noise": true, "seed": 3},
  "subject": {"side": "right", "seed": 2, "num_betas": 8},
  "motion": {"type": "rocking", "seed": 2, "start_s": 0.25, "frames": 4}
})");
  fs::remove_all(session);
  const int code = RunChild({"sim", "record", (dir / "scene.json").string(), "-o", session.string(),
                        "--quiet"},
                       dir / "sim-record.log");
  EXPECT_EQ(code, 0) << ReadText(dir / "sim-record.log");
  return session;
}

// A plan over the session: 2 framesets per task (2 recon chunks, shape, 2 fit chunks, finish).
inline fs::path WritePlan(const fs::path& dir, const fs::path& session, const std::string& name,
                          const fs::path& output) {
  const nlohmann::json plan = {
      {"format", "footscan-batch-plan"},
      {"version", 1},
      {"output", output.string()},
      {"steps", {"reconstruct", "label", "fit"}},
      {"sessions", {{{"name", "rock"}, {"path", session.string()},
                     {"calibration", (session / "truth" / "rig.json").string()},
                     {"frames", ":"}, {"side", "right"}}}},
      {"options", {{"reconstruct", {{"frames_in_flight", 1}}}, {"fit", {{"shape_frames", 2}}}}},
      {"executor", {{"frames_per_task", 2}, {"retries", 2},
                    {"slurm", {{"cpus_per_task", 1}, {"mem_per_task_mb", 1500},
                               {"poll_seconds", 1.0}, {"time_limit", "00:10:00"}}}}}};
  const fs::path file = dir / (name + ".json");
  WriteJsonFileAtomic(file, plan);
  return file;
}

// Drops the fields that depend on timing, on the run or on the output folder.
inline void StripRunFields(nlohmann::json& json) {
  if (json.is_object()) {
    for (const char* key : {"seconds", "shape_seconds", "tracking_seconds", "mean_frame_seconds",
                            "info"}) {
      json.erase(key);
    }
    for (auto& [key, value] : json.items()) StripRunFields(value);
  } else if (json.is_array()) {
    for (auto& value : json) StripRunFields(value);
  }
}

// The session outputs under OUT/rock (recon frames, labels, fit), relative path -> content
// (PLY bytes, JSON without run fields). The recon chunks' summary.json (a run's own report:
// computed vs skipped, wall times) and lock files are left out.
inline std::map<std::string, std::string> SessionOutputs(const fs::path& out) {
  std::map<std::string, std::string> files;
  const fs::path root = out / "rock";
  for (const auto& entry : fs::recursive_directory_iterator(root)) {
    if (!entry.is_regular_file()) continue;
    const std::string name = entry.path().filename().string();
    if (name.front() == '.' || name == "summary.json") continue;
    const std::string rel = fs::relative(entry.path(), root).string();
    if (entry.path().extension() == ".json") {
      nlohmann::json json = ReadJsonFile(entry.path());
      StripRunFields(json);
      files[rel] = json.dump(1);
    } else {
      files[rel] = ReadText(entry.path());
    }
  }
  return files;
}

inline void ExpectSameOutputs(const fs::path& a, const fs::path& b) {
  const auto files_a = SessionOutputs(a), files_b = SessionOutputs(b);
  std::vector<std::string> names_a, names_b;
  for (const auto& [name, _] : files_a) names_a.push_back(name);
  for (const auto& [name, _] : files_b) names_b.push_back(name);
  ASSERT_EQ(names_a, names_b);
  // 4 frames: mesh + record each, labels, fit record + 2 meshes, shape.json, fit.json.
  EXPECT_EQ(files_a.size(), 4u * (2 + 1 + 3) + 2);
  for (const auto& [name, content] : files_a) {
    EXPECT_TRUE(content == files_b.at(name)) << name << " differs between " << a << " and " << b;
  }
}

inline nlohmann::json Summary(const fs::path& out) {
  return ReadJsonFile(out / "batch-summary.json");
}

}  // namespace footscan::batch_test
