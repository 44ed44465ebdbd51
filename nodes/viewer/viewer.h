#pragma once
// viewer: shows a stream live in an OpenCV HighGUI window, the feedback a person scanning a room
// watches. Needs a display: without one, Start() fails with a clear message (leave the viewer out
// of headless launch files).
//
//   inputs:   image : ImageMsg   (source = "image") or
//             frame : RgbdFrame  (source = "frame"), colour shown as captured
//   parameters:
//     source : string = "image"  'image' (ImageMsg) or 'frame' (RgbdFrame)
//     title : string = "relume"  window title
//     only_name : string = ""  only images of this name
//     max_fps : double = 30 [Hz]  redraw rate limit

#include <chrono>
#include <memory>

#include "lib/graph/node.h"
#include "msgs/image_msg.h"
#include "msgs/rgbd_frame.h"

namespace relume::nodes {

struct ViewerParams {
  std::string source = "image";
  std::string title = "relume";
  std::string only_name;  // "" = every image
  double max_fps = 30;
};

class Viewer : public graph::Node {
 public:
  explicit Viewer(const graph::NodeConfig& config);
  void Start() override;
  void OnEndOfStream() override;

 private:
  void Show(const cv::Mat& bgr8);
  std::string source_, title_, only_name_;
  double max_fps_;
  std::chrono::steady_clock::time_point last_draw_{};
  uint64_t shown_ = 0;
};

}  // namespace relume::nodes
