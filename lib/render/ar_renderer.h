#pragma once
// ArRenderer: one camera stream's AR pipeline (method.md section 4), independent of the graph.
//   Place(objects)  a new placement: rebuild the scene, fit rho and alpha_loss again on the next
//                   frame, drop the temporal history.
//   Prepare(size)   one frame with no light ahead of the stream, so that the first is not slower.
//   Render(frame)   differential path tracing against the learned field, temporal reprojection,
//                   a-trous filtering of the added image, compositing into I_B.
// What a scene does not need is not done: with no objects the frame comes back untouched and
// nothing is traced; with only diffuse objects no specular branch is ever taken; with no
// saturated model the HDR compensation is skipped.

#include <memory>
#include <optional>
#include <string>
#include <vector>

#include <Eigen/Geometry>
#include <opencv2/core.hpp>

#include "lib/core/camera_calibration.h"
#include "lib/io/color_linearizer.h"
#include "lib/render/ar_scene.h"
#include "lib/render/denoiser.h"
#include "lib/render/differential_renderer.h"
#include "lib/render/distant_radiance.h"
#include "lib/render/emitter_sampler.h"
#include "lib/render/hdr_fit.h"

namespace relume::render {

// What a path sees when it reaches the distant region.
enum class DistantSource : uint8_t {
  kField,           // the learned field at the hit point (the method)
  kEnvironmentMap,  // one map of the field captured at a single point (the paper's baseline)
};
enum class EnvmapCentre : uint8_t { kRoomCentre, kObjects };
// "field", "environment_map"; "room_centre", "objects". The parsers return false for anything else.
const char* ToString(DistantSource s);
const char* ToString(EnvmapCentre c);
bool Parse(const std::string& text, DistantSource* out);
bool Parse(const std::string& text, EnvmapCentre* out);

struct ArRendererParams {
  RenderParams render;
  DistantSource distant = DistantSource::kField;
  // The environment map's capture point (the room's bounding-box centre, or the objects' local
  // region's) and width in texels; it is captured again whenever the field or the HDR
  // compensation changes.
  EnvmapCentre envmap_centre = EnvmapCentre::kRoomCentre;
  int envmap_width = 512;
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
  // The emitters (from the emitter fit) to sample, and whose radiance stands in for the HDR
  // compensation; null or empty: none. A new set drops the temporal history.
  void SetEmitters(std::shared_ptr<const core::EmitterSet> set);
  const EmitterSampler* emitters() const { return emitters_.get(); }
  // The camera's gain for the frames rendered next: their codes' linear values over the field's
  // units (a learner's LearningStats gain times its exposure ratio); 1 is the field's own scale.
  // The added light is composited at it, and the HDR fit compares the field with I_B over it.
  // Throws std::invalid_argument for a gain that is not finite and positive.
  void SetFrameGain(const Eigen::Vector3f& gain_rgb);
  const Eigen::Vector3f& frame_gain() const { return gain_rgb_; }
  // distant_override, when given, replaces what params().distant says paths see at distant hits;
  // the HDR fit always uses the field.
  ArFrame Render(const cv::Mat& background_bgr8, const core::CameraCalibration& calibration,
                 const Eigen::Isometry3d& world_from_camera,
                 const std::shared_ptr<const core::RadianceField>& field, uint64_t frame_index,
                 const DistantRadiance* distant_override = nullptr);

  // Runs one frame at this size and view ahead of the stream, with no light, and keeps nothing
  // of it but the ray table and the temporal filter's buffers (not its history): the first
  // frame otherwise pays for first touching its buffers, which later frames reuse (the temporal
  // filter's own, the rest from the heap: graph::ConfigureProcessForStreaming). On room_c that
  // is ~8,000 page faults, 130 ms against 43 for the next view. Returns its milliseconds (0 with
  // no objects placed).
  double Prepare(const core::CameraCalibration& calibration, int width, int height,
                 const Eigen::Isometry3d& world_from_camera);

  const ArScene* scene() const { return scene_.get(); }
  const std::optional<HdrFitResult>& fit() const { return fit_; }
  // The environment map in use (DistantSource::kEnvironmentMap, after a frame), or null.
  const EnvironmentMap* environment_map() const { return envmap_ ? &*envmap_ : nullptr; }
  const ArRendererParams& params() const { return params_; }
  // The HDR compensation in use (from the fit).
  HdrCompensation hdr() const;

 private:
  void FitIfDue(const cv::Mat& background_bgr8, const Eigen::Isometry3d& world_from_camera,
                const core::RadianceField& field, uint64_t frame_index, ArFrame* out);
  void UseCalibration(const core::CameraCalibration& calibration, int width, int height);
  void TraceAndFilter(const cv::Mat& background_bgr8, const core::CameraCalibration& calibration,
                      const Eigen::Isometry3d& world_from_camera, const RenderParams& rp,
                      const DistantRadiance& distant, const EmitterSampler* lights,
                      TemporalAccumulator* temporal, ArFrame* out) const;
  const EnvironmentMap& CurrentEnvironmentMap(
      const std::shared_ptr<const core::RadianceField>& field);

  std::shared_ptr<const core::TriangleMesh> room_;
  ArRendererParams params_;
  std::unique_ptr<ArScene> scene_;
  std::vector<bool> skip_filter_;           // mirrors
  std::vector<float> max_view_change_deg_;  // per object, for the temporal filter
  std::optional<HdrFitResult> fit_;
  std::unique_ptr<EmitterSampler> emitters_;
  uint64_t next_fit_frame_ = 0;  // after a fit found no local pixel, wait before trying again
  TemporalAccumulator temporal_;
  // The field and HDR compensation the environment map was captured from.
  std::optional<EnvironmentMap> envmap_;
  std::weak_ptr<const core::RadianceField> envmap_field_;
  HdrCompensation envmap_hdr_;
  const core::CameraCalibration* calibration_ = nullptr;
  Eigen::Vector3f gain_rgb_ = Eigen::Vector3f::Ones();
  std::unique_ptr<geometry::PixelRayTable> rays_;
  std::unique_ptr<io::ColorLinearizer> linearizer_;
};

}  // namespace relume::render
