#pragma once
// ArRenderer: one camera stream's AR pipeline (method.md section 4), independent of the graph.
//   Place(objects)  a new placement: rebuild the scene, fit rho and alpha_loss again on the next
//                   frame, drop the temporal history.
//   Render(frame)   differential path tracing against the learned field, temporal reprojection,
//                   a-trous filtering of the added image, compositing into I_B.
// What a scene does not need is not done: with no objects the frame comes back untouched and
// nothing is traced; with only diffuse objects no specular branch is ever taken; with no
// saturated model the HDR compensation is skipped.

#include <memory>
#include <optional>
#include <vector>

#include <Eigen/Geometry>
#include <opencv2/core.hpp>

#include "lib/core/camera_calibration.h"
#include "lib/io/color_linearizer.h"
#include "lib/render/ar_scene.h"
#include "lib/render/denoiser.h"
#include "lib/render/differential_renderer.h"
#include "lib/render/hdr_fit.h"

namespace relume::render {

struct ArRendererParams {
  RenderParams render;
  double local_margin = 0.1;
  bool hdr = true;  // fit alpha_loss where models saturate
  HdrFitParams fit;
  std::optional<Eigen::Vector3f> rho_fixed;  // skip the rho fit
  bool temporal = true;
  TemporalParams temporal_params;
  bool denoise = true;
  ATrousParams atrous;
};

struct ArFrame {
  cv::Mat composite_bgr8;
  DifferentialImage diff;  // noisy
  cv::Mat added_filtered;  // after temporal and a-trous (= diff.added when both are off)
  bool traced = false;     // false: the frame passed through untouched
  bool fitted = false;     // the HDR fit ran on this frame
  double render_ms = 0, denoise_ms = 0, fit_ms = 0, total_ms = 0;
};

class ArRenderer {
 public:
  ArRenderer(std::shared_ptr<const core::TriangleMesh> room_world, ArRendererParams params);

  void Place(const std::vector<core::VirtualObject>& objects);
  // distant_override, when given, replaces the learned field at distant hits (the
  // environment-map baseline); the HDR fit still uses the field.
  ArFrame Render(const cv::Mat& background_bgr8, const core::CameraCalibration& calibration,
                 const Eigen::Isometry3d& world_from_camera,
                 const std::shared_ptr<const core::RadianceField>& field, uint64_t frame_index,
                 const DistantRadiance* distant_override = nullptr);

  const ArScene* scene() const { return scene_.get(); }
  const std::optional<HdrFitResult>& fit() const { return fit_; }
  const ArRendererParams& params() const { return params_; }
  // The HDR compensation in use (from the fit).
  HdrCompensation hdr() const;

 private:
  std::shared_ptr<const core::TriangleMesh> room_;
  ArRendererParams params_;
  std::unique_ptr<ArScene> scene_;
  std::vector<bool> skip_filter_;  // mirrors
  std::optional<HdrFitResult> fit_;
  uint64_t next_fit_frame_ = 0;  // after a fit found no local pixel, wait before trying again
  TemporalAccumulator temporal_;
  const core::CameraCalibration* calibration_ = nullptr;
  std::unique_ptr<geometry::PixelRayTable> rays_;
  std::unique_ptr<io::ColorLinearizer> linearizer_;
};

}  // namespace relume::render
