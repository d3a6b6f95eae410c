// SIGKILL of the recorder process at random moments (issue 13), repeated 22 times: the test
// binary re-executes itself as a child that runs the real Recorder (3 sim cameras, sim trigger
// at 50 Hz, small frames, segment roll-overs during the run) and reports over a pipe every
// trigger pulse fired and, every 10 ms, the frames each camera has written. The parent waits
// until the child is recording (its first pulse reported: session, cameras, threads and trigger
// are up), stops it at a seeded random moment spread over the recording (SIGSTOP, so that every
// report already sent is read), then kills it with SIGKILL, runs RecoverSession and checks:
//   - the session recovers without damaged records and VerifySession finds no problem;
//   - nothing written is lost: every camera has at least the frames it had reported written;
//   - at most the frames in flight are lost, per camera: pulses fired minus frames recovered
//     <= buffer_count (frames in the camera driver) + queue_frames (the recorder's queue) + 2
//     (the frame being rendered and the one being copied), the bound of docs/reliability.md;
//   - frames keep their pulse order and the sim test pattern's sequence in their pixels.
// The whole run takes well under a minute (about 1 s per kill). At sanitizer speed the rate is
// divided and the duration and deadlines multiplied by FOOTSCAN_TEST_TIME_SCALE (the same
// pulses per recording, the same bound).
#include <gtest/gtest.h>
#include <poll.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstring>
#include <random>
#include <string>
#include <thread>

#include "capture/recorder.h"
#include "capture/session_reader.h"
#include "capture/session_test_util.h"
#include "capture/session_tools.h"
#include "core/test_time_scale.h"
#include "drivers/sim/sim_backend.h"
#include "drivers/sim/sim_trigger.h"
#include "drivers/sim/sim_trigger_bus.h"

namespace footscan {
namespace {

constexpr int kCameras = 3;
constexpr int kWidth = 160;
constexpr int kHeight = 128;
constexpr double kRateHz = 50.0;
constexpr double kDurationS = 0.8;
constexpr int kBufferCount = 4;
constexpr int kQueueFrames = 8;
constexpr uint64_t kInFlightBound = kBufferCount + kQueueFrames + 2;
constexpr char kChildFlag[] = "--recorder-kill-child";

// One report of the child, atomic on the pipe (< PIPE_BUF).
struct Message {
  uint32_t type;  // kStarted, kPulse (value = pulse id), kWritten (slot, value = frames)
  uint32_t slot;
  uint64_t value;
};
constexpr uint32_t kStarted = 1;
constexpr uint32_t kPulse = 2;
constexpr uint32_t kWritten = 3;

void Send(int fd, Message message) {
  if (::write(fd, &message, sizeof(message)) != sizeof(message)) ::_exit(5);
}

CaptureConfig ChildConfig(const std::filesystem::path& output) {
  nlohmann::json cams = nlohmann::json::array();
  for (int i = 0; i < kCameras; ++i) {
    cams.push_back({{"name", "cam" + std::to_string(i)}, {"uri", "sim:cam" + std::to_string(i)},
                    {"exposure_s", 0.001}, {"buffer_count", kBufferCount}});
  }
  const double scale = TestTimeScale();
  const nlohmann::json doc = {
      {"version", 1}, {"output", output.string()}, {"frame_rate_hz", kRateHz / scale},
      {"duration_s", kDurationS * scale}, {"trigger", {{"uri", "sim-trigger:rig"}}}, {"cameras", cams},
      {"writer", {{"queue_frames", kQueueFrames}, {"segment_max_bytes", 1 << 20},
                  {"preallocate_bytes", 256 << 10}, {"sync_interval_s", 0.05}}}};
  Expected<CaptureConfig> config = ParseCaptureConfig(doc, "capture.json", "/");
  if (!config) {
    std::fprintf(stderr, "%s\n", config.status().ToString().c_str());
    ::_exit(3);
  }
  return *config;
}

// The child: records one session, reporting to `fd`, until it ends or is killed.
[[noreturn]] void RunChild(const std::filesystem::path& folder, int fd) {
  CameraManager manager;
  std::vector<SimCameraSpec> specs;
  for (int i = 0; i < kCameras; ++i) {
    SimCameraSpec spec;
    spec.name = "cam" + std::to_string(i);
    spec.sensor_width = kWidth;
    spec.sensor_height = kHeight;
    specs.push_back(spec);
  }
  if (!manager.AddBackend(CreateSimBackend(specs)).ok()) ::_exit(3);
  if (!manager.AddTriggerBackend(CreateSimTriggerBackend({"rig"})).ok()) ::_exit(3);
  SimTriggerBus::Instance().Subscribe("rig", [fd](const TriggerPulse& pulse) {
    Send(fd, {kPulse, 0, pulse.pulse_id});
  });
  Recorder recorder(manager, ChildConfig(folder));
  recorder.SetStatusCallback([fd](const RecorderStatus& status) {
    for (size_t slot = 0; slot < status.cameras.size(); ++slot) {
      Send(fd, {kWritten, static_cast<uint32_t>(slot), status.cameras[slot].frames});
    }
  }, 0.01);
  Send(fd, {kStarted, 0, 0});
  Expected<RecorderSummary> summary = recorder.Run();
  ::_exit(summary ? 0 : 4);
}

// What the parent learnt from the child before it died.
struct ChildReports {
  bool started = false;
  uint64_t pulses = 0;  // pulses fired (highest pulse id + 1)
  std::vector<uint64_t> written = std::vector<uint64_t>(kCameras, 0);

  void Add(const Message& m) {
    if (m.type == kStarted) started = true;
    if (m.type == kPulse) pulses = std::max(pulses, m.value + 1);
    if (m.type == kWritten && m.slot < written.size()) {
      written[m.slot] = std::max(written[m.slot], m.value);
    }
  }
};

// Reads every message that arrives on `fd` until `done(reports)` holds, `deadline` passes or
// the pipe ends; returns whether `done` held.
template <typename Done>
bool ReadUntil(int fd, ChildReports& reports, std::chrono::steady_clock::time_point deadline,
               Done done) {
  Message m{};
  while (!done(reports)) {
    const auto left = std::chrono::duration_cast<std::chrono::milliseconds>(
        deadline - std::chrono::steady_clock::now()).count();
    if (left <= 0) return false;
    pollfd p{fd, POLLIN, 0};
    if (::poll(&p, 1, static_cast<int>(left)) <= 0) continue;
    if (::read(fd, &m, sizeof(m)) != sizeof(m)) return false;
    reports.Add(m);
  }
  return true;
}

// Every report still in the pipe (the child is stopped or dead).
void Drain(int fd, ChildReports& reports) {
  Message m{};
  pollfd p{fd, POLLIN, 0};
  while (::poll(&p, 1, 0) > 0 && (p.revents & POLLIN) && ::read(fd, &m, sizeof(m)) == sizeof(m)) {
    reports.Add(m);
  }
}

struct KillOutcome {
  bool finished_first = false;  // the recording had ended (and finalized) before the kill
  uint64_t max_lost = 0;        // over the cameras: pulses fired minus frames recovered
  uint64_t frames = 0;          // recovered, all cameras
};

// Checks the recovered session against what the child reported.
void CheckRecovered(const std::filesystem::path& folder, const ChildReports& reports,
                    KillOutcome& outcome) {
  Expected<RecoverReport> report = RecoverSession(folder);
  ASSERT_TRUE(report) << report.status().ToString();
  EXPECT_TRUE(report->damaged.empty()) << report->damaged.front().ToString();
  outcome.finished_first = report->was_complete;
  Expected<SessionReader> reader = SessionReader::Open(folder);
  ASSERT_TRUE(reader) << reader.status().ToString();
  ASSERT_EQ(reader->num_cameras(), static_cast<size_t>(kCameras));
  for (size_t slot = 0; slot < kCameras; ++slot) {
    const std::vector<FrameLocation>& frames = reader->frames(slot);
    outcome.frames += frames.size();
    EXPECT_GE(frames.size(), reports.written[slot]) << "camera " << slot << " lost written frames";
    const uint64_t lost = reports.pulses - std::min<uint64_t>(reports.pulses, frames.size());
    outcome.max_lost = std::max(outcome.max_lost, lost);
    EXPECT_LE(lost, kInFlightBound) << "camera " << slot << ": " << reports.pulses
                                    << " pulses fired, " << frames.size() << " frames recovered";
    for (size_t i = 1; i < frames.size(); ++i) {
      ASSERT_LT(frames[i - 1].meta.frame.pulse_id, frames[i].meta.frame.pulse_id);
    }
    if (!frames.empty()) {
      EXPECT_LT(frames.back().meta.frame.pulse_id, std::max<uint64_t>(reports.pulses, 1));
    }
    for (size_t i : {size_t{0}, frames.size() / 2, frames.size() - 1}) {
      if (i >= frames.size()) continue;
      Expected<SessionFrame> frame = reader->ReadFrame(slot, i);
      ASSERT_TRUE(frame) << frame.status().ToString();
      EXPECT_EQ(DecodeTestPatternSequence(frame->image), frame->meta.frame.sequence);
    }
  }
  Expected<VerifyReport> verify = VerifySession(folder);
  ASSERT_TRUE(verify) << verify.status().ToString();
  EXPECT_TRUE(verify->ok()) << verify->problems.front().ToString();
}

// Starts the child recording into `folder`; returns its pid and the pipe's read end.
std::pair<pid_t, int> SpawnChild(const std::filesystem::path& folder) {
  int fds[2];
  if (::pipe(fds) != 0) return {-1, -1};
  const pid_t pid = ::fork();
  if (pid == 0) {
    ::close(fds[0]);
    const std::string fd = std::to_string(fds[1]);
    ::execl("/proc/self/exe", "recorder_kill_child", kChildFlag, folder.c_str(), fd.c_str(),
            static_cast<char*>(nullptr));
    ::_exit(127);
  }
  ::close(fds[1]);
  return {pid, fds[0]};
}

TEST(RecorderKillFaultsTest, SigkillAtRandomMomentsThenRecoverLosesAtMostTheFramesInFlight) {
  constexpr int kKills = 22;
  const double scale = TestTimeScale();
  std::mt19937 rng(20261213);
  // Kill moments spread over the whole recording, from its first pulse to just past its
  // planned end (finalization).
  std::uniform_real_distribution<double> moment(0.0, (kDurationS + 0.1) * scale);
  uint64_t max_lost = 0, frames = 0;
  int finished_first = 0, with_frames = 0;
  for (int run = 0; run < kKills; ++run) {
    SCOPED_TRACE("kill " + std::to_string(run));
    testing::TempDir dir("recorder_kill" + std::to_string(run));
    const auto folder = dir.path() / "s";
    const auto [child, fd] = SpawnChild(folder);
    ASSERT_GT(child, 0);
    ChildReports reports;
    // Wait until the child records (its first pulse fired), then the random moment.
    const auto deadline = std::chrono::steady_clock::now() + ScaledBudget(std::chrono::seconds(30));
    const bool recording =
        ReadUntil(fd, reports, deadline, [](const ChildReports& r) { return r.pulses > 0; });
    ASSERT_TRUE(recording) << (reports.started ? "the child started but fired no pulse"
                                               : "the child did not start");
    const double at = moment(rng);
    ReadUntil(fd, reports,
              std::chrono::steady_clock::now() +
                  std::chrono::microseconds(static_cast<int64_t>(at * 1e6)),
              [](const ChildReports&) { return false; });
    ::kill(child, SIGSTOP);  // frozen: every report it made is in the pipe
    int wstatus = 0;
    ASSERT_EQ(::waitpid(child, &wstatus, WUNTRACED), child);
    Drain(fd, reports);
    if (WIFSTOPPED(wstatus)) {
      ::kill(child, SIGKILL);
      ASSERT_EQ(::waitpid(child, &wstatus, 0), child);
      Drain(fd, reports);
    }
    ::close(fd);
    // A child that ran to its end exited 0 before the kill; otherwise SIGKILL ended it.
    ASSERT_TRUE(WIFSIGNALED(wstatus) || (WIFEXITED(wstatus) && WEXITSTATUS(wstatus) == 0))
        << "the child failed with exit code " << WEXITSTATUS(wstatus);
    // The child was recording (a pulse fired), so its session exists.
    ASSERT_TRUE(std::filesystem::exists(folder / "session.json"));
    KillOutcome outcome;
    CheckRecovered(folder, reports, outcome);
    if (HasFatalFailure()) return;
    max_lost = std::max(max_lost, outcome.max_lost);
    frames += outcome.frames;
    finished_first += outcome.finished_first ? 1 : 0;
    with_frames += outcome.frames > 0 ? 1 : 0;
    std::printf("kill %2d at %.3f s: %3llu pulses, %4llu frames recovered, max lost %llu%s\n", run,
                at, static_cast<unsigned long long>(reports.pulses),
                static_cast<unsigned long long>(outcome.frames),
                static_cast<unsigned long long>(outcome.max_lost),
                outcome.finished_first ? " (had finished)" : "");
  }
  std::printf("%d kills, %d with frames recorded, %d after the recording had finished; max "
              "frames lost per camera %llu (bound %llu); %llu frames recovered\n",
              kKills, with_frames, finished_first, static_cast<unsigned long long>(max_lost),
              static_cast<unsigned long long>(kInFlightBound),
              static_cast<unsigned long long>(frames));
  RecordProperty("max_frames_lost_per_camera", static_cast<int>(max_lost));
  // The kills must test something: most of them land mid-recording with frames on disk.
  EXPECT_GE(with_frames - finished_first, kKills / 2);
}

}  // namespace
}  // namespace footscan

int main(int argc, char** argv) {
  if (argc == 4 && std::strcmp(argv[1], footscan::kChildFlag) == 0) {
    footscan::RunChild(argv[2], std::atoi(argv[3]));
  }
  ::testing::InitGoogleTest(&argc, argv);
  return RUN_ALL_TESTS();
}
