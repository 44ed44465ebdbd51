// Injected faults, through the shipped binary and nodes: a disk that fills, a dataset file that
// disappears, Ctrl-C or SIGTERM in a realtime graph. Each must end with an error naming the node
// and the file, and leave everything already written readable and consistently indexed.
#include <signal.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include <gtest/gtest.h>
#include <opencv2/imgcodecs.hpp>

#include "apps/relume/cli.h"
#include "lib/io/rgbd_dataset.h"

extern char** environ;

namespace relume {
namespace {

namespace fs = std::filesystem;

const std::string kSource = RELUME_SOURCE_DIR;
const std::string kRelume = RELUME_BINARY;

fs::path Fresh(const std::string& name) {
  const fs::path dir = fs::temp_directory_path() / ("relume_fault_" + name);
  fs::remove_all(dir);
  fs::create_directories(dir);
  return dir;
}

std::string Read(const fs::path& p) {
  std::ifstream in(p);
  return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}

int Lines(const fs::path& p) {
  std::ifstream in(p);
  int n = 0;
  for (std::string line; std::getline(in, line);) n += !line.empty() && line[0] != '#';
  return n;
}

// Every frame the recording lists reads back whole, rgb.txt and depth.txt list the same
// frames, and no half-written file is left. Returns the frame count.
int CheckRecording(const fs::path& root) {
  EXPECT_EQ(Lines(root / "rgb.txt"), Lines(root / "depth.txt")) << root;
  io::RgbdDataset d = io::OpenRgbdDataset(root.string());
  for (const auto& f : d.frames) {
    EXPECT_FALSE(f.depth_path.empty()) << f.color_path;
    const cv::Mat c = cv::imread(f.color_path, cv::IMREAD_COLOR);
    const cv::Mat z = cv::imread(f.depth_path, cv::IMREAD_ANYDEPTH);
    EXPECT_FALSE(c.empty()) << f.color_path << " does not decode";
    EXPECT_FALSE(z.empty()) << f.depth_path << " does not decode";
  }
  for (const auto& e : fs::recursive_directory_iterator(root))
    EXPECT_EQ(e.path().string().find(".partial"), std::string::npos) << e.path();
  return static_cast<int>(d.frames.size());
}

// Runs `relume run launch` with its output folder `mnt` on a tmpfs of `size` in a mount
// namespace of its own, then copies what it wrote to `copy`. Returns relume's exit status, or
// -1 where this machine cannot make a mount namespace.
int RunOnASmallDisk(const fs::path& launch, const fs::path& mnt, const std::string& size,
                    const fs::path& copy, std::string* err) {
  fs::create_directories(mnt);
  fs::create_directories(copy);
  const fs::path log = copy.parent_path() / "stderr.txt";
  const std::string script = "mount -t tmpfs -o size=" + size + " tmpfs '" + mnt.string() +
                             "' || exit 77; '" + kRelume + "' run '" + launch.string() +
                             "' --stats '' -q 2>'" + log.string() + "'; rc=$?; cp -a '" +
                             mnt.string() + "/.' '" + copy.string() + "/'; exit $rc";
  const fs::path script_file = copy.parent_path() / "run.sh";
  std::ofstream(script_file) << script << "\n";
  const std::string cmd = "unshare -m sh '" + script_file.string() + "' >/dev/null 2>&1";
  const int status = std::system(cmd.c_str());
  *err = Read(log);
  if (!WIFEXITED(status)) return -2;
  const int rc = WEXITSTATUS(status);
  // 77: the mount was refused; 126, 127: no unshare; 1 with nothing logged: unshare refused.
  return rc == 77 || rc == 126 || rc == 127 || (rc == 1 && err->empty()) ? -1 : rc;
}

TEST(FaultInjection, RecorderOnAFullDiskNamesItselfAndTheFileAndKeepsEveryListedFrame) {
  const fs::path dir = Fresh("full_recorder");
  const fs::path launch = dir / "record.yaml";
  std::ofstream(launch) << "nodes:\n"
                           "  - {type: test_pattern_camera, name: camera, params: {frames: 0}}\n"
                           "  - {type: recorder, name: recorder, params: {out: "
                        << (dir / "mnt" / "rec").string() << "}}\n";
  std::string err;
  const int rc = RunOnASmallDisk(launch, dir / "mnt", "3m", dir / "copy", &err);
  if (rc == -1) GTEST_SKIP() << "no mount namespace here (unshare -m, mount -t tmpfs)";
  EXPECT_EQ(rc, 1) << err;
  EXPECT_NE(err.find("node 'recorder'"), std::string::npos) << err;
  EXPECT_NE(err.find((dir / "mnt" / "rec").string()), std::string::npos) << err;
  EXPECT_NE(err.find("No space left on device"), std::string::npos) << err;
  EXPECT_GT(CheckRecording(dir / "copy" / "rec"), 2);
}

TEST(FaultInjection, ImageWriterOnAFullDiskNamesItselfAndTheFileAndKeepsWholeImages) {
  const fs::path dir = Fresh("full_images");
  const fs::path launch = dir / "feedback.yaml";
  std::ofstream(launch)
      << "nodes:\n"
         "  - {type: sim_camera, name: camera, params: {scene: "
      << kSource
      << "/launch/default_scene/scene.yaml, frames: 100000, width: 64, height: 48, focal_px: 52, "
         "spp: 1, max_bounces: 1}}\n"
         "  - {type: raycaster, name: raycaster, params: {mesh: "
      << kSource
      << "/launch/default_scene/room.ply}}\n"
         "  - {type: illumination_learner, name: learner, params: {feedback_every: 1}}\n"
         "  - {type: image_writer, name: feedback_writer, remap: {image: feedback}, params: "
         "{pattern: \""
      << (dir / "mnt").string() << "/fb_{seq:06}.png\"}}\n";
  std::string err;
  const int rc = RunOnASmallDisk(launch, dir / "mnt", "256k", dir / "copy", &err);
  if (rc == -1) GTEST_SKIP() << "no mount namespace here (unshare -m, mount -t tmpfs)";
  EXPECT_EQ(rc, 1) << err;
  EXPECT_NE(err.find("node 'feedback_writer'"), std::string::npos) << err;
  EXPECT_NE(err.find((dir / "mnt").string() + "/fb_"), std::string::npos) << err;
  EXPECT_NE(err.find("No space left on device"), std::string::npos) << err;
  int images = 0;
  for (const auto& e : fs::directory_iterator(dir / "copy")) {
    EXPECT_EQ(e.path().extension(), ".png") << e.path() << ": a half-written file was left";
    EXPECT_FALSE(cv::imread(e.path().string(), cv::IMREAD_UNCHANGED).empty()) << e.path();
    ++images;
  }
  EXPECT_GT(images, 2);
}

int RunCli(std::vector<std::string> words, std::string* err) {
  std::vector<char*> argv;
  words.insert(words.begin(), "relume");
  for (auto& w : words) argv.push_back(w.data());
  testing::internal::CaptureStderr();
  const int rc = cli::RelumeMain(static_cast<int>(argv.size()), argv.data());
  *err = testing::internal::GetCapturedStderr();
  return rc;
}

TEST(FaultInjection, ADatasetFileRemovedBeforeItsTurnStopsTheReplayNamingIt) {
  const fs::path dir = Fresh("removed");
  const fs::path record = dir / "record.yaml", replay = dir / "replay.yaml";
  std::ofstream(record) << "nodes:\n"
                           "  - {type: test_pattern_camera, name: camera, params: {frames: 10, "
                           "width: 64, height: 48, focal_px: 52}}\n"
                           "  - {type: recorder, name: recorder, params: {out: "
                        << (dir / "log").string() << "}}\n";
  std::string err;
  ASSERT_EQ(RunCli({"run", record.string(), "--stats", "", "-q"}, &err), 0) << err;
  io::RgbdDataset d = io::OpenRgbdDataset((dir / "log").string());
  ASSERT_EQ(d.frames.size(), 10u);
  fs::remove(d.frames[6].depth_path);
  std::ofstream(replay) << "nodes:\n"
                           "  - {type: dataset_replay, name: replay, params: {path: "
                        << (dir / "log").string()
                        << ", on_bad_frame: stop}}\n"
                           "  - {type: recorder, name: recorder, params: {out: "
                        << (dir / "again").string() << "}}\n";
  EXPECT_EQ(RunCli({"run", replay.string(), "--stats", "", "-q"}, &err), 1);
  EXPECT_NE(err.find("node 'replay'"), std::string::npos) << err;
  EXPECT_NE(err.find(d.frames[6].depth_path), std::string::npos) << err;
  // The six frames before it were passed on and written whole.
  EXPECT_EQ(CheckRecording(dir / "again"), 6);
}

// Ctrl-C, or SIGTERM (systemd, docker stop, roslaunch), in a realtime graph: the sources stop,
// what is queued drains, and the recording ends on a whole frame with every listed frame
// readable.
void StopARealtimeRecording(int signal, const std::string& name) {
  const fs::path dir = Fresh(name);
  const fs::path launch = dir / "record.yaml";
  std::ofstream(launch) << "mode: realtime\nnodes:\n"
                           "  - {type: test_pattern_camera, name: camera, params: {frames: 0}}\n"
                           "  - {type: recorder, name: recorder, params: {out: "
                        << (dir / "rec").string() << "}}\n";
  std::string a0 = kRelume, a1 = "run", a2 = launch.string(), a3 = "--stats", a4 = "", a5 = "-q";
  char* argv[] = {a0.data(), a1.data(), a2.data(), a3.data(), a4.data(), a5.data(), nullptr};
  pid_t pid = 0;
  ASSERT_EQ(posix_spawn(&pid, kRelume.c_str(), nullptr, nullptr, argv, environ), 0);
  // Until it has written a few frames.
  for (int i = 0; i < 200 && Lines(dir / "rec" / "depth.txt") < 5; ++i)
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
  ASSERT_EQ(kill(pid, signal), 0);
  int status = 0;
  pid_t done = 0;
  for (int i = 0; i < 300 && done == 0; ++i) {
    done = waitpid(pid, &status, WNOHANG);
    if (done == 0) std::this_thread::sleep_for(std::chrono::milliseconds(50));
  }
  if (done == 0) {
    kill(pid, SIGKILL);
    waitpid(pid, &status, 0);
    FAIL() << "relume did not stop within 15 s of signal " << signal;
  }
  ASSERT_TRUE(WIFEXITED(status)) << "ended by signal " << WTERMSIG(status);
  EXPECT_EQ(WEXITSTATUS(status), 0);
  const int frames = CheckRecording(dir / "rec");
  EXPECT_GE(frames, 5);
  EXPECT_EQ(Lines(dir / "rec" / "groundtruth.txt"), frames);
}

TEST(FaultInjection, CtrlCInARealtimeGraphLeavesAConsistentRecording) {
  StopARealtimeRecording(SIGINT, "sigint");
}

TEST(FaultInjection, SigtermInARealtimeGraphLeavesAConsistentRecording) {
  StopARealtimeRecording(SIGTERM, "sigterm");
}

}  // namespace
}  // namespace relume
