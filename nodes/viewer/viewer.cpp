#include "nodes/viewer/viewer.h"

#include <opencv2/highgui.hpp>

#include "lib/graph/node_registry.h"
#include "lib/io/display.h"

namespace relume::nodes {
namespace {
const ViewerParams kDefaults;
}  // namespace

Viewer::Viewer(const graph::NodeConfig& config)
    : Node(config),
      source_(DeclareParam("source", kDefaults.source, "",
                           "'image' (ImageMsg) or 'frame' (RgbdFrame)")),
      title_(DeclareParam("title", kDefaults.title, "", "window title")),
      only_name_(DeclareParam("only_name", kDefaults.only_name, "", "only images of this name")),
      max_fps_(DeclareParam("max_fps", kDefaults.max_fps, "Hz", "redraw rate limit")) {
  if (source_ == "image") {
    DeclareInput<msgs::ImageMsg>(
        "image",
        [this](const std::shared_ptr<const msgs::ImageMsg>& m) {
          if (!only_name_.empty() && m->name != only_name_) return;
          Show(io::ToDisplayBgr8(m->image, m->encoding == msgs::ImageEncoding::kBgrLinear32F));
        },
        "images to show", graph::QueuePolicy::KeepLast(1));
  } else if (source_ == "frame") {
    DeclareInput<msgs::RgbdFrame>(
        "frame", [this](const std::shared_ptr<const msgs::RgbdFrame>& m) { Show(m->color_bgr8); },
        "frames to show", graph::QueuePolicy::KeepLast(1));
  } else {
    ThrowParamError("source", "must be 'image' or 'frame', got '" + source_ + "'");
  }
  if (!(max_fps_ > 0)) ThrowParamError("max_fps", "must be > 0");
}

void Viewer::Start() {
  const std::string reason = io::DisplayUnavailableReason();
  if (!reason.empty()) throw std::runtime_error(reason);
  cv::namedWindow(title_, cv::WINDOW_AUTOSIZE);
}

void Viewer::Show(const cv::Mat& bgr8) {
  const auto now = std::chrono::steady_clock::now();
  if (shown_ > 0 && now - last_draw_ < std::chrono::duration<double>(1.0 / max_fps_)) return;
  last_draw_ = now;
  cv::imshow(title_, bgr8);
  cv::waitKey(1);  // HighGUI draws only while it processes events
  ++shown_;
}

void Viewer::OnEndOfStream() {
  cv::destroyWindow(title_);
}

}  // namespace relume::nodes

RELUME_REGISTER_NODE(relume::nodes::Viewer, "viewer",
                     "Shows an ImageMsg or RgbdFrame stream live in a HighGUI window")
