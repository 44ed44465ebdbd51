// The viewer under a virtual X server: the window must really show the stream's pixels.
#include <signal.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cstdlib>
#include <filesystem>
#include <thread>

#include <gtest/gtest.h>

#include "lib/graph/executor.h"
#include "lib/graph/graph.h"
#include "lib/graph/launch_file.h"

// Xlib defines macros (None, Status, Bool) that clash with C++ code; it comes last.
#include <X11/Xlib.h>
#include <X11/Xutil.h>

extern char** environ;

namespace relume {
namespace {

class Xvfb {
 public:
  explicit Xvfb(const std::string& display) : display_(display) {
    for (const char* p : {"/usr/bin/Xvfb", "/usr/local/bin/Xvfb"}) {
      if (std::filesystem::exists(p)) binary_ = p;
    }
    if (binary_.empty()) return;
    std::string screen = "1024x768x24";
    // -noreset: an X server resets when its last client leaves, and refuses connections while it
    // does; the readiness probe below is such a client, and the viewer connected mid-reset.
    std::vector<std::string> args = {binary_, display_,    "-screen", "0",
                                     screen,  "-nolisten", "tcp",     "-noreset"};
    std::vector<char*> argv;
    for (auto& a : args) argv.push_back(a.data());
    argv.push_back(nullptr);
    if (posix_spawn(&pid_, binary_.c_str(), nullptr, nullptr, argv.data(), environ) != 0) pid_ = 0;
    for (int i = 0; i < 100 && pid_; ++i) {
      if (Display* d = XOpenDisplay(display_.c_str())) {
        XCloseDisplay(d);
        ready_ = true;
        break;
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(50));
    }
  }
  ~Xvfb() {
    if (pid_) {
      kill(pid_, SIGTERM);
      waitpid(pid_, nullptr, 0);
    }
  }
  bool ready() const { return ready_; }
  bool installed() const { return !binary_.empty(); }

 private:
  std::string display_, binary_;
  pid_t pid_ = 0;
  bool ready_ = false;
};

// Pixels of the root window equal to (b, g, r).
int CountColour(const std::string& display, int b, int g, int r) {
  Display* d = XOpenDisplay(display.c_str());
  if (!d) return -1;
  Window root = DefaultRootWindow(d);
  XWindowAttributes attr;
  XGetWindowAttributes(d, root, &attr);
  XImage* img = XGetImage(d, root, 0, 0, attr.width, attr.height, AllPlanes, ZPixmap);
  int n = 0;
  for (int y = 0; y < attr.height; ++y) {
    for (int x = 0; x < attr.width; ++x) {
      unsigned long p = XGetPixel(img, x, y);
      if (static_cast<int>(p & 0xff) == b && static_cast<int>((p >> 8) & 0xff) == g &&
          static_cast<int>((p >> 16) & 0xff) == r) {
        ++n;
      }
    }
  }
  XDestroyImage(img);
  XCloseDisplay(d);
  return n;
}

TEST(Viewer, ShowsTheStreamUnderXvfb) {
  Xvfb x(":87");
  if (!x.installed()) GTEST_SKIP() << "Xvfb is not installed (scripts/install-deps.sh installs it)";
  ASSERT_TRUE(x.ready()) << "Xvfb did not start";
  setenv("DISPLAY", ":87", 1);
  auto graph = graph::BuildGraph(
      graph::LoadLaunchString("mode: realtime\nnodes:\n"
                              "  - {type: test_source, name: src, params: {count: 40, period_ms: "
                              "50, bgr: [200, 30, 90], size: [64, 48]}}\n"
                              "  - {type: viewer, name: view, remap: {image: out}}\n",
                              "viewer.yaml"));
  // Look at the screen until the stream ends: a loaded machine may take a while to map the
  // window, which is not what this test is about.
  int seen = -1;
  std::atomic<bool> running{true};
  std::thread probe([&] {
    while (running.load() && seen < 64 * 48) {
      std::this_thread::sleep_for(std::chrono::milliseconds(100));
      seen = std::max(seen, CountColour(":87", 200, 30, 90));
    }
  });
  graph::RunResult r = graph::RunGraph(graph);
  running.store(false);
  probe.join();
  unsetenv("DISPLAY");
  ASSERT_TRUE(r.ok) << r.error;
  EXPECT_GE(seen, 64 * 48) << "the viewer's window does not show the 64x48 test image";
}

TEST(Viewer, NoDisplayIsAClearError) {
  const char* old = std::getenv("DISPLAY");
  std::string saved = old ? old : "";
  setenv("DISPLAY", ":86", 1);  // nothing listens there
  auto graph = graph::BuildGraph(
      graph::LoadLaunchString("nodes:\n  - {type: test_source, name: src, params: {count: 3}}\n"
                              "  - {type: viewer, name: view, remap: {image: out}}\n",
                              "viewer.yaml"));
  graph::RunResult r = graph::RunGraph(graph);
  if (saved.empty())
    unsetenv("DISPLAY");
  else
    setenv("DISPLAY", saved.c_str(), 1);
  EXPECT_FALSE(r.ok);
  EXPECT_EQ(r.failed_node, "view");
  EXPECT_NE(r.error.find("cannot open X display ':86'"), std::string::npos) << r.error;
}

}  // namespace
}  // namespace relume
