#pragma once
// ar_renderer: composites virtual objects into camera frames with the learned light
// (lib/render/ar_renderer.h; method.md section 4).
//
//   inputs:   frame : RgbdFrame                 I_B
//             pose : PoseStamped                paired with the frame by stamp
//             snapshot : IlluminationSnapshot   the learned field; a frame is rendered with the
//                                               first snapshot stamped at or after it
//             scene : VirtualScene              a new message places the objects anew
//   outputs:  image : ImageMsg    "ar", CV_8UC3, camera codes; I_B unchanged where nothing is
//                                 traced (no objects, lost pose, before start_seq)
//             mask_M : ImageMsg   "mask_M", CV_32FC1, object coverage M
//             mask_a : ImageMsg   "mask_a", CV_32FC1, local coverage a
//   params:   mesh (required)      the real room's mesh, world frame
//             spp (2), max_depth (4), seed (1), denoise (true), temporal (true),
//             atrous_iterations (5), local_margin (0.1), hdr (true), tau_max (0.95),
//             n_t (2048), fit_pixels (256), rho ([] = fitted; else [r, g, b]),
//             start_seq (0: frames before it pass through), summary ("" or a JSON path)

#include <deque>
#include <memory>
#include <vector>

#include "lib/graph/node.h"
#include "lib/graph/stamp_pairer.h"
#include "lib/render/ar_renderer.h"
#include "msgs/illumination_snapshot.h"
#include "msgs/image_msg.h"
#include "msgs/pose_stamped.h"
#include "msgs/rgbd_frame.h"
#include "msgs/virtual_scene.h"

namespace relume::nodes {

class ArRendererNode : public graph::Node {
 public:
  explicit ArRendererNode(const graph::NodeConfig& config);
  void Start() override;
  void OnEndOfStream() override;

 private:
  using Pair =
      std::pair<std::shared_ptr<const msgs::RgbdFrame>, std::shared_ptr<const msgs::PoseStamped>>;
  void Drain(bool all);
  void Process(const Pair& p);

  std::string mesh_path_, summary_path_;
  uint64_t start_seq_;
  render::ArRendererParams params_;
  graph::OutputPort<msgs::ImageMsg>& image_out_;
  graph::OutputPort<msgs::ImageMsg>& mask_M_out_;
  graph::OutputPort<msgs::ImageMsg>& mask_a_out_;
  graph::StampPairer<msgs::RgbdFrame, msgs::PoseStamped> pairer_;
  std::deque<Pair> pending_;
  std::shared_ptr<const msgs::IlluminationSnapshot> snapshot_;
  std::shared_ptr<const msgs::VirtualScene> scene_;
  std::unique_ptr<render::ArRenderer> renderer_;
  std::vector<double> total_ms_, render_ms_, denoise_ms_;
  uint64_t passed_through_ = 0, traced_pixels_ = 0, pixels_ = 0, specular_events_ = 0;
};

}  // namespace relume::nodes
