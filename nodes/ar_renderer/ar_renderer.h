#pragma once
// ar_renderer: composites virtual objects into camera frames with the learned light
// (lib/render/ar_renderer.h; method.md section 4). Its defaults are render::ArRendererParams'
// and ArRendererNodeParams'.
//
//   inputs:
//     scene : VirtualScene  a new message places the objects anew
//     stats : LearningStats  [optional] the learner's: each learned frame's camera gain (its
//                            gain times its exposure ratio), at which that frame's added light
//                            is composited and I_B is compared with the field; a frame takes
//                            its own, else the last before it; unpublished: 1, the field's scale
//     frame : RgbdFrame  I_B; the first one's size and view prepare the renderer
//                        (ArRenderer::Prepare) while it waits for its snapshot
//     pose : PoseStamped  paired with the frame by stamp
//     snapshot : IlluminationSnapshot  the learned field, and its emitters where an
//                                      emitter_fitter gave them; a frame is rendered with the field
//                                      of the first snapshot stamped at or after it (or the newest
//                                      one, for a backlog and at the end); fed from a learner's
//                                      'last' port, it renders once learning is over
//   outputs:
//     image : ImageMsg  "ar", CV_8UC3, camera codes; I_B unchanged where nothing is traced (no
//                       objects, lost pose, before start_seq)
//     mask_M : ImageMsg  "mask_M", CV_32FC1, object coverage M
//     mask_a : ImageMsg  "mask_a", CV_32FC1, local coverage a
//     render_stats : ArFrameStats  what each frame did and cost, with the HDR fit in use
//   parameters:
//     mesh : string (required)  the real room's mesh
//     summary : string = ""  JSON summary written at the end ('' = none)
//     start_seq : int = 0  frames with a smaller sequence number pass through
//     spp : int = 2  primary rays per pixel
//     max_depth : int = 4  bounces after the primary hit
//     seed : int = 1  random stream
//     denoise : bool = true  a-trous filter the added image
//     temporal : bool = true  temporal reprojection
//     atrous_iterations : int = 5  a-trous passes
//     local_margin : double = 0.1  Omega_L = objects' box scaled by 1 + this
//     hdr : bool = true  fit alpha_loss where models saturate
//     tau_max : double = 0.95  saturation level of a model's intercept
//     n_t : int = 2048  irradiance rays per fitted pixel
//     fit_pixels : int = 256  local pixels in the fit
//     rho : list of double = []  local reflectance [r, g, b]; [] = fitted
//     distant : string = "field"  what paths see in Omega_D: 'field' or 'environment_map'
//     envmap_at : string = "room_centre"  the map's capture point: 'room_centre' or 'objects'
//     envmap_width : int = 512 [texels]  the map's width

#include <array>
#include <deque>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "lib/graph/node.h"
#include "lib/graph/stamp_pairer.h"
#include "lib/render/ar_renderer.h"
#include "msgs/ar_frame_stats.h"
#include "msgs/illumination_snapshot.h"
#include "msgs/image_msg.h"
#include "msgs/learning_stats.h"
#include "msgs/pose_stamped.h"
#include "msgs/rgbd_frame.h"
#include "msgs/virtual_scene.h"

namespace relume::nodes {

// What the node adds to the renderer.
struct ArRendererNodeParams {
  std::string mesh, summary;
  int64_t start_seq = 0;
};

class ArRendererNode : public graph::Node {
 public:
  explicit ArRendererNode(const graph::NodeConfig& config);
  void Start() override;
  void OnEndOfStream() override;

 private:
  using Pair =
      std::pair<std::shared_ptr<const msgs::RgbdFrame>, std::shared_ptr<const msgs::PoseStamped>>;
  void DeclareRenderParams();
  void PrepareOnce(const Pair& p);
  void Drain(bool all);
  void Process(const Pair& p);
  Eigen::Vector3f GainAt(int64_t stamp_ns) const;
  msgs::ArFrameStats Stats(const msgs::Header& header, const render::ArFrame& f) const;

  ArRendererNodeParams node_;
  render::ArRendererParams params_;
  graph::OutputPort<msgs::ImageMsg>& image_out_;
  graph::OutputPort<msgs::ImageMsg>& mask_M_out_;
  graph::OutputPort<msgs::ImageMsg>& mask_a_out_;
  graph::OutputPort<msgs::ArFrameStats>& stats_out_;
  graph::StampPairer<msgs::RgbdFrame, msgs::PoseStamped> pairer_;
  std::deque<Pair> pending_;
  std::shared_ptr<const core::RadianceField> field_;  // the last field published
  std::shared_ptr<const core::EmitterSet> emitters_;  // the last emitters fitted
  // The learned frames' camera gains (stamp, RGB), the last kKeptGains of them.
  static constexpr size_t kKeptGains = 256;
  std::deque<std::pair<int64_t, Eigen::Vector3f>> gains_;
  std::vector<std::array<double, 4>> frame_gains_;  // [seq, R, G, B] of each rendered frame
  int64_t snapshot_stamp_ns_ = 0;                   // of the last snapshot message
  bool any_snapshot_ = false;
  std::shared_ptr<const msgs::VirtualScene> scene_;
  std::unique_ptr<render::ArRenderer> renderer_;
  std::vector<double> total_ms_, render_ms_, denoise_ms_;
  std::optional<double> prepare_ms_;  // the renderer's Prepare, once a frame gave its size
  uint64_t passed_through_ = 0, traced_pixels_ = 0, pixels_ = 0, specular_events_ = 0;
};

}  // namespace relume::nodes
