#include "nodes/raycaster/raycaster.h"

#include <chrono>
#include <cmath>
#include <iostream>

#include "lib/core/param_error.h"
#include "lib/core/stats.h"
#include "lib/geometry/mesh_io.h"
#include "lib/graph/node_registry.h"

namespace relume::nodes {

Raycaster::Raycaster(const graph::NodeConfig& config)
    : Node(config),
      mesh_topic_(DeclareParam("mesh_topic", false, "",
                               "take the mesh from the 'mesh' input (a mesh_fusion node) instead "
                               "of the mesh file")),
      mesh_path_(mesh_topic_
                     ? DeclareParam<std::string>("mesh", "", "", "room mesh, world frame")
                     : DeclareRequiredParam<std::string>("mesh", "", "room mesh, world frame")),
      samples_out_(DeclareOutput<msgs::SurfaceSamples>("samples", "surface samples per frame")) {
  auto& p = params_;
  p.pixel_stride = DeclareParam("pixel_stride", p.pixel_stride, "px", "use every n-th pixel");
  const std::vector<double> whole_image;  // SurfaceSamplerParams::roi is empty: all of it
  const auto roi = DeclareParam("roi", whole_image, "px", "[x, y, width, height]; [] = all");
  p.check_depth =
      DeclareParam("check_depth", p.check_depth, "", "reject hits the depth disagrees with");
  p.depth_tolerance_m =
      DeclareParam("depth_tolerance_m", p.depth_tolerance_m, "m", "absolute depth tolerance");
  p.depth_tolerance_rel = DeclareParam("depth_tolerance_rel", p.depth_tolerance_rel, "",
                                       "depth tolerance per metre of depth");
  p.grazing_limit_deg =
      DeclareParam("grazing_limit_deg", p.grazing_limit_deg, "deg", "largest view-to-normal angle");
  p.grazing_weight_deg =
      DeclareParam("grazing_weight_deg", p.grazing_weight_deg, "deg",
                   "beyond this view angle a sample counts cos(angle)/cos(this); 90 = off");
  p.depth_edge_px = DeclareParam("depth_edge_px", p.depth_edge_px, "px",
                                 "reject pixels this near a depth jump; 0 = off");
  p.depth_edge_rel =
      DeclareParam("depth_edge_rel", p.depth_edge_rel, "", "a depth jump, per metre of depth");
  p.saturation_edge_px =
      DeclareParam("saturation_edge_px", p.saturation_edge_px, "px",
                   "reject saturated pixels this near a far darker one (a source's blur); 0 = off");
  p.saturation_edge_dark = DeclareParam("saturation_edge_dark", p.saturation_edge_dark, "",
                                        "far darker: below this share of the top code's radiance");
  geometry::MotionBlurParams blur;
  blur.shutter_s = DeclareParam("shutter_s", blur.shutter_s, "s",
                                "the colour camera's exposure time (a frame's reported one "
                                "where it has one): samples count less the more the camera's "
                                "motion blurs them; 0 = off");
  blur.half_weight_px = DeclareParam("blur_half_weight_px", blur.half_weight_px, "px",
                                     "the blur at which a sample counts half");
  blur.min_weight =
      DeclareParam("blur_min_weight", blur.min_weight, "", "the least a blurred sample counts");
  try {
    blur_ = std::make_unique<geometry::MotionBlurWeigher>(blur);
  } catch (const core::ParamError& e) {
    ThrowParamError(e.name(), e.complaint());
  }
  if (params_.pixel_stride < 1) ThrowParamError("pixel_stride", "must be >= 1");
  if (params_.depth_edge_px < 0) ThrowParamError("depth_edge_px", "must be >= 0");
  if (!(params_.depth_edge_rel > 0) || !std::isfinite(params_.depth_edge_rel)) {
    ThrowParamError("depth_edge_rel", "must be finite and > 0");
  }
  if (params_.saturation_edge_px < 0) ThrowParamError("saturation_edge_px", "must be >= 0");
  if (!(params_.saturation_edge_dark >= 0 && params_.saturation_edge_dark <= 1)) {
    ThrowParamError("saturation_edge_dark", "must be in [0, 1]");
  }
  if (!roi.empty()) {
    if (roi.size() != 4 || roi[2] < 1 || roi[3] < 1 || roi[0] < 0 || roi[1] < 0) {
      ThrowParamError("roi", "must be [] or [x, y, width, height] with width, height >= 1");
    }
    params_.roi = cv::Rect(static_cast<int>(roi[0]), static_cast<int>(roi[1]),
                           static_cast<int>(roi[2]), static_cast<int>(roi[3]));
  }
  if (params_.depth_tolerance_m < 0) ThrowParamError("depth_tolerance_m", "must be >= 0");
  if (params_.depth_tolerance_rel < 0) ThrowParamError("depth_tolerance_rel", "must be >= 0");
  if (!(params_.grazing_limit_deg > 0 && params_.grazing_limit_deg <= 90)) {
    ThrowParamError("grazing_limit_deg", "must be in (0, 90]");
  }
  if (!(params_.grazing_weight_deg > 0 && params_.grazing_weight_deg <= 90)) {
    ThrowParamError("grazing_weight_deg", "must be in (0, 90]");
  }
  // Declared first: in lockstep a frame's mesh (same stamp) comes before the frame.
  if (mesh_topic_) {
    DeclareInput<msgs::RoomMesh>(
        "mesh", [this](const auto& m) { OnMesh(m); }, "the room mesh as it grows");
  }
  DeclareInput<msgs::RgbdFrame>(
      "frame",
      [this](const auto& f) {
        if (auto p = pairer_.AddA(f)) Process(p->first, p->second);
      },
      "frames to sample");
  DeclareInput<msgs::PoseStamped>(
      "pose",
      [this](const auto& pose) {
        if (auto p = pairer_.AddB(pose)) Process(p->first, p->second);
      },
      "camera pose per frame");
}

void Raycaster::Start() {
  if (!mesh_topic_) {
    sampler_ =
        std::make_unique<geometry::FrameSampler>(geometry::LoadMeshScene(mesh_path_), params_);
  }
}

void Raycaster::OnMesh(const std::shared_ptr<const msgs::RoomMesh>& m) {
  if (!m->mesh || m->version == mesh_version_ || m->mesh->triangles.empty()) return;
  sampler_ = std::make_unique<geometry::FrameSampler>(geometry::MakeMeshScene(*m->mesh), params_);
  mesh_version_ = m->version;
  ++meshes_;
}

void Raycaster::Process(const std::shared_ptr<const msgs::RgbdFrame>& frame,
                        const std::shared_ptr<const msgs::PoseStamped>& pose) {
  if (!frame->calibration) throw std::runtime_error("frame without calibration");
  msgs::SurfaceSamples out;
  out.header = {frame->header.stamp_ns, frame->header.seq, "world"};
  out.world_from_camera = pose->world_from_camera;
  out.status = pose->status;
  if (pose->status != msgs::TrackingStatus::kOk || !sampler_) {
    // No mesh yet (mesh_topic) reads as a frame the map is not ready for.
    if (pose->status == msgs::TrackingStatus::kOk) {
      out.status = msgs::TrackingStatus::kUninitialized;
      ++no_mesh_;
    } else {
      ++skipped_;
    }
    out.samples.image_width = frame->calibration->intrinsics.width;
    out.samples.image_height = frame->calibration->intrinsics.height;
    out.samples.focal_px = core::MeanFocalPx(frame->calibration->intrinsics);
    samples_out_.Publish(std::move(out));
    return;
  }
  const std::shared_ptr<msgs::SurfaceSamples> m = pool_.Acquire();
  m->header = out.header;
  m->world_from_camera = out.world_from_camera;
  m->status = out.status;
  const auto t0 = std::chrono::steady_clock::now();
  sampler_->Sample(frame->color_bgr8, frame->depth_raw, *frame->calibration,
                   pose->world_from_camera, frame->exposure_s, &m->samples);
  const double blur_px =
      blur_->Weigh(pose->world_from_camera, pose->header.stamp_ns, frame->calibration->intrinsics,
                   frame->exposure_s, &m->samples);
  if (blur_px > 0) blur_px_.push_back(blur_px);
  m->raycast_ms =
      std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
  totals_ += m->samples.counts;
  ++frames_;
  samples_out_.Publish(std::shared_ptr<const msgs::SurfaceSamples>(m));
}

void Raycaster::OnEndOfStream() {
  const auto& t = totals_;
  std::cerr << "relume: " << Context() << ": " << frames_ << " frames (" << skipped_
            << " skipped for their pose), " << t.pixels << " pixels: used " << t.used
            << " (saturated " << t.saturated << ", no depth " << t.no_depth
            << "), rejected: no hit " << t.no_hit << ", depth mismatch " << t.depth_mismatch
            << ", depth edge " << t.depth_edge << ", saturation edge " << t.saturation_edge
            << ", grazing " << t.grazing << ", invalid " << t.invalid
            << "; sample buffers: " << pool_.kept() << " kept, reused for " << pool_.reused()
            << " of " << frames_ << " frames";
  if (mesh_topic_) {
    std::cerr << "; " << meshes_ << " meshes taken, " << no_mesh_ << " frames before the first";
  }
  if (!blur_px_.empty()) {
    std::cerr << "; motion blur weighed in " << blur_px_.size() << " frames, median "
              << core::Median(blur_px_) << " px";
  }
  std::cerr << "\n";
}

}  // namespace relume::nodes

RELUME_REGISTER_NODE(
    relume::nodes::Raycaster, "raycaster",
    "Ray-casts each pixel onto the room mesh: RgbdFrame + PoseStamped -> SurfaceSamples")
