#include "nodes/mesh_fusion/mesh_fusion.h"

#include <chrono>
#include <filesystem>
#include <iostream>

#include "lib/core/param_error.h"
#include "lib/geometry/mesh_io.h"
#include "lib/graph/node_registry.h"

namespace relume::nodes {
namespace {

double MsSince(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
}

}  // namespace

MeshFusionNode::MeshFusionNode(const graph::NodeConfig& config)
    : Node(config), mesh_out_(DeclareOutput<msgs::RoomMesh>("mesh", "the room mesh so far")) {
  auto& p = params_;
  p.voxel_m = DeclareParam("voxel_m", p.voxel_m, "m", "voxel edge");
  p.sdf_trunc_voxels =
      DeclareParam("sdf_trunc_voxels", p.sdf_trunc_voxels, "", "truncation distance, in voxels");
  p.depth_max_m = DeclareParam("depth_max_m", p.depth_max_m, "m", "readings beyond are left out");
  p.depth_stride = DeclareParam("depth_stride", p.depth_stride, "px",
                                "readings used to find the blocks a frame touches");
  p.max_memory_mb = DeclareParam("max_memory_mb", p.max_memory_mb, "MB",
                                 "the volume's limit; 0 = what the machine has available");
  auto& o = outlier_;
  o.k = DeclareParam("outlier_k", o.k, "",
                     "statistical outlier removal (PCL) on each depth map before fusion: the "
                     "neighbours each reading is compared with; 0 = off");
  o.std_mul = DeclareParam("outlier_std", o.std_mul, "",
                           "readings farther than this many standard deviations from their "
                           "neighbours' mean distance are removed");
  o.stride = DeclareParam("outlier_stride", o.stride, "px",
                          "the filter looks at every n-th reading (the others keep the verdict of "
                          "the nearest one it looked at)");
  node_.simplify = DeclareParam<std::string>(
      "simplify", node_.simplify, "",
      "'final' (the mesh written and published at the end), 'always' (every published mesh too) "
      "or 'never': vertex clustering and quadric collapse (lib/geometry/mesh_simplify.h)");
  simplify_.cluster_m = DeclareParam("simplify_cluster_m", simplify_.cluster_m, "m",
                                     "vertex-clustering cell; 0 = none");
  simplify_.max_error_m = DeclareParam("simplify_error_m", simplify_.max_error_m, "m",
                                       "largest surface displacement of a collapse; 0 = no "
                                       "collapse");
  node_.publish_every = DeclareParam("publish_every", node_.publish_every, "frames",
                                     "fused frames between two published meshes; 0 = only the "
                                     "last");
  node_.out = DeclareParam("out", node_.out, "", "PLY file for the final mesh ('' = none)");
  if (node_.publish_every < 0) ThrowParamError("publish_every", "must be >= 0");
  if (node_.simplify != "final" && node_.simplify != "always" && node_.simplify != "never") {
    ThrowParamError("simplify", "must be 'final', 'always' or 'never'");
  }
  try {
    geometry::Validate(simplify_);
    geometry::Validate(params_);
    geometry::Validate(outlier_);
  } catch (const core::ParamError& e) {
    ThrowParamError(e.name(), e.complaint());
  }
  DeclareInput<msgs::RgbdFrame>(
      "frame",
      [this](const auto& f) {
        if (auto pr = pairer_.AddA(f)) Process(pr->first, pr->second);
      },
      "frames to fuse");
  DeclareInput<msgs::PoseStamped>(
      "pose",
      [this](const auto& pose) {
        if (auto pr = pairer_.AddB(pose)) Process(pr->first, pr->second);
      },
      "camera pose per frame");
}

void MeshFusionNode::ExtractNew(bool final_mesh) {
  auto t0 = std::chrono::steady_clock::now();
  auto mesh = std::make_shared<core::TriangleMesh>(fusion_->ExtractMesh());
  extract_ms_ += MsSince(t0);
  raw_triangles_ = mesh->triangles.size();
  if (node_.simplify == "always" || (final_mesh && node_.simplify == "final")) {
    t0 = std::chrono::steady_clock::now();
    mesh = std::make_shared<core::TriangleMesh>(geometry::SimplifyMesh(*mesh, simplify_));
    simplify_ms_ += MsSince(t0);
  }
  mesh->source = "mesh_fusion '" + name() + "' after " + std::to_string(frames_) + " frames";
  mesh_ = std::move(mesh);
  ++version_;
  since_publish_ = 0;
}

void MeshFusionNode::Process(const std::shared_ptr<const msgs::RgbdFrame>& frame,
                             const std::shared_ptr<const msgs::PoseStamped>& pose) {
  if (!frame->calibration) throw std::runtime_error("frame without calibration");
  last_header_ = {frame->header.stamp_ns, frame->header.seq, "world"};
  if (pose->status != msgs::TrackingStatus::kOk) {
    ++lost_;
  } else if (frame->depth_raw.empty()) {
    ++no_depth_;
  } else {
    if (!fusion_) fusion_ = std::make_unique<geometry::TsdfFusion>(params_);
    cv::Mat depth = registrar_.InColor(frame->depth_raw, *frame->calibration);
    if (outlier_.k > 0) {
      const auto t0 = std::chrono::steady_clock::now();
      depth = depth.clone();
      outliers_removed_ += geometry::RemoveDepthOutliers(outlier_, *frame->calibration, &depth);
      filter_ms_ += MsSince(t0);
    }
    const auto t0 = std::chrono::steady_clock::now();
    bool fused = false;
    try {
      fused = fusion_->Integrate(frame->color_bgr8, depth, *frame->calibration,
                                 pose->world_from_camera);
    } catch (const geometry::FusionError& e) {
      throw std::runtime_error(std::string(e.what()) + " (frame " +
                               std::to_string(frame->header.seq) + "; " + std::to_string(frames_) +
                               " frames fused before it)");
    }
    fuse_ms_ += MsSince(t0);
    if (fused) {
      ++frames_;
      ++since_publish_;
      // The first fused frame's mesh at once, so that learning starts with the stream.
      if (node_.publish_every > 0 &&
          (version_ == 0 || since_publish_ >= static_cast<uint64_t>(node_.publish_every))) {
        ExtractNew(false);
      }
    } else {
      ++no_depth_;
    }
  }
  msgs::RoomMesh out;
  out.header = last_header_;
  out.mesh = mesh_;
  out.version = version_;
  out.frames = frames_;
  mesh_out_.Publish(std::move(out));
}

void MeshFusionNode::OnEndOfStream() {
  if (frames_ == 0) {
    throw std::runtime_error(
        "no frame was fused: " + std::to_string(lost_) + " frames had no usable pose and " +
        std::to_string(no_depth_) +
        " had no depth reading within depth_max_m=" + std::to_string(params_.depth_max_m) + " m");
  }
  // The final mesh differs from the last published one when frames came after it, or when only
  // the final one is simplified.
  if (since_publish_ > 0 || version_ == 0 || node_.simplify == "final") {
    ExtractNew(true);
    msgs::RoomMesh out;  // the final mesh, for a consumer that is still running
    out.header = last_header_;
    out.mesh = mesh_;
    out.version = version_;
    out.frames = frames_;
    mesh_out_.Publish(std::move(out));
  }
  if (mesh_->triangles.empty()) {
    throw std::runtime_error(
        "the " + std::to_string(frames_) + " fused frames gave no surface: voxel_m=" +
        std::to_string(params_.voxel_m) + " may be finer than the depth's noise and quantisation");
  }
  if (!node_.out.empty()) {
    const std::filesystem::path parent = std::filesystem::path(node_.out).parent_path();
    if (!parent.empty()) std::filesystem::create_directories(parent);
    geometry::SaveMeshPly(*mesh_, node_.out);
  }
  const double n = static_cast<double>(frames_);
  std::cerr << "relume: " << Context() << ": " << frames_ << " frames fused (" << lost_
            << " without a pose, " << no_depth_ << " without depth), " << fusion_->blocks()
            << " blocks, " << fusion_->MemoryMb() << " MB; mesh " << mesh_->vertices.size()
            << " vertices, " << mesh_->triangles.size() << " triangles (" << raw_triangles_
            << " before simplifying, in " << simplify_ms_ << " ms); fusion " << fuse_ms_ / n
            << " ms/frame";
  if (outlier_.k > 0) {
    std::cerr << ", outlier filter " << filter_ms_ / n << " ms/frame (" << outliers_removed_
              << " readings removed)";
  }
  std::cerr << ", " << version_ << " meshes extracted in " << extract_ms_ << " ms"
            << (node_.out.empty() ? "" : "; written to " + node_.out) << "\n";
}

}  // namespace relume::nodes

RELUME_REGISTER_NODE(relume::nodes::MeshFusionNode, "mesh_fusion",
                     "Fuses RGB-D frames with poses into a room mesh (TSDF, Open3D): RgbdFrame + "
                     "PoseStamped -> RoomMesh")
