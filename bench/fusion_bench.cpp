// Mesh from a scan, two ways, on the same frames: Open3D's ScalableTSDFVolume (what relume fuse
// ships, lib/geometry/tsdf_fusion.h) and PCL's Poisson surface reconstruction over the
// back-projected depth with per-frame normals (the common PCL route). Each mesh's distance to
// the dataset's own mesh (median, p90, share within 1 cm), and the time each took in this run.
//
//   fusion_bench [dataset=../shared/data/room_a] [voxel_m=0.01] [frame_stride=1]
#include <chrono>
#include <cstdio>
#include <filesystem>

#include <pcl/features/normal_3d_omp.h>
#include <pcl/filters/voxel_grid.h>
#include <pcl/point_types.h>
#include <pcl/surface/poisson.h>

#include "lib/geometry/mesh_distance.h"
#include "lib/geometry/mesh_io.h"
#include "lib/geometry/mesh_simplify.h"
#include "lib/geometry/tsdf_fusion.h"
#include "lib/graph/process_setup.h"
#include "lib/io/calibration_io.h"
#include "lib/io/rgbd_dataset.h"

using namespace relume;
using Clock = std::chrono::steady_clock;
namespace fs = std::filesystem;

double MsSince(Clock::time_point t0) {
  return std::chrono::duration<double, std::milli>(Clock::now() - t0).count();
}

void Print(const char* what, const core::TriangleMesh& m, const core::TriangleMesh& truth,
           double ms) {
  const auto d = geometry::MeshToMeshDistance(m, truth, 100000);
  std::printf(
      "%-34s %9zu triangles  median %6.2f mm  p90 %7.2f mm  within 1 cm %5.1f %%  %8.0f ms\n", what,
      m.triangles.size(), 1e3 * d.median_m, 1e3 * d.p90_m, 100 * d.within_1cm, ms);
}

int main(int argc, char** argv) {
  graph::ConfigureProcessForStreaming();
  const std::string root = argc > 1 ? argv[1] : "../shared/data/room_a";
  const double voxel = argc > 2 ? std::atof(argv[2]) : 0.01;
  const size_t stride = argc > 3 ? std::max(1, std::atoi(argv[3])) : 1;
  if (!fs::exists(fs::path(root) / "rgb.txt")) {
    std::fprintf(stderr, "fusion_bench: no dataset at %s\n", root.c_str());
    return 2;
  }
  const io::RgbdDataset ds = io::OpenRgbdDataset(root);
  const core::CameraCalibration calib = io::LoadCalibration(ds.calibration_path);
  const core::TriangleMesh truth = geometry::LoadMesh((fs::path(root) / "mesh/scene.ply").string());
  const auto& K = calib.intrinsics;
  std::vector<io::FrameImages> frames;
  std::vector<Eigen::Isometry3d> poses;
  for (size_t i = 0; i < ds.frames.size(); i += stride) {
    if (!ds.frames[i].world_from_camera) continue;
    frames.push_back(io::LoadFrameImages(ds.frames[i], ds.layout, K.width, K.height));
    poses.push_back(*ds.frames[i].world_from_camera);
  }
  std::printf("%s: %zu frames, voxel %.3f m\n", root.c_str(), frames.size(), voxel);

  // Open3D TSDF.
  geometry::TsdfFusionParams p;
  p.voxel_m = voxel;
  auto t0 = Clock::now();
  geometry::TsdfFusion fusion(p);
  for (size_t k = 0; k < frames.size(); ++k) {
    fusion.Integrate(frames[k].color_bgr8, frames[k].depth_raw, calib, poses[k]);
  }
  const double integrate_ms = MsSince(t0);
  t0 = Clock::now();
  const core::TriangleMesh raw = fusion.ExtractMesh();
  const double extract_ms = MsSince(t0);
  t0 = Clock::now();
  const core::TriangleMesh simple = geometry::SimplifyMesh(raw, {});
  const double simplify_ms = MsSince(t0);
  std::printf(
      "Open3D TSDF: %.1f ms/frame integrating, %.0f ms marching cubes, %.0f ms simplifying, "
      "%.0f MB\n",
      integrate_ms / frames.size(), extract_ms, simplify_ms, fusion.MemoryMb());
  Print("Open3D TSDF, marching cubes", raw, truth, integrate_ms + extract_ms);
  Print("Open3D TSDF, simplified (shipped)", simple, truth,
        integrate_ms + extract_ms + simplify_ms);

  // PCL: back-projected depth, normals per frame (oriented to its camera), a voxel grid, Poisson.
  t0 = Clock::now();
  pcl::PointCloud<pcl::PointNormal>::Ptr all(new pcl::PointCloud<pcl::PointNormal>);
  for (size_t k = 0; k < frames.size(); ++k) {
    pcl::PointCloud<pcl::PointXYZ>::Ptr cloud(new pcl::PointCloud<pcl::PointXYZ>);
    const cv::Mat& d = frames[k].depth_raw;
    for (int v = 0; v < d.rows; v += 2) {
      for (int u = 0; u < d.cols; u += 2) {
        const uint16_t raw_z = d.at<uint16_t>(v, u);
        if (raw_z == 0) continue;
        const double z = raw_z / calib.depth_scale;
        if (z > p.depth_max_m) continue;
        cloud->push_back(pcl::PointXYZ(static_cast<float>((u - K.cx) * z / K.fx),
                                       static_cast<float>((v - K.cy) * z / K.fy),
                                       static_cast<float>(z)));
      }
    }
    pcl::NormalEstimationOMP<pcl::PointXYZ, pcl::Normal> ne;
    ne.setInputCloud(cloud);
    ne.setKSearch(16);
    ne.setViewPoint(0, 0, 0);
    pcl::PointCloud<pcl::Normal> normals;
    ne.compute(normals);
    const Eigen::Matrix3f R = poses[k].linear().cast<float>();
    const Eigen::Vector3f t = poses[k].translation().cast<float>();
    for (size_t i = 0; i < cloud->size(); ++i) {
      if (!std::isfinite(normals[i].normal_x)) continue;
      const Eigen::Vector3f x = R * (*cloud)[i].getVector3fMap() + t;
      const Eigen::Vector3f n = R * normals[i].getNormalVector3fMap();
      pcl::PointNormal q;
      q.getVector3fMap() = x;
      q.getNormalVector3fMap() = n;
      all->push_back(q);
    }
  }
  pcl::VoxelGrid<pcl::PointNormal> grid;
  grid.setInputCloud(all);
  grid.setLeafSize(static_cast<float>(voxel), static_cast<float>(voxel), static_cast<float>(voxel));
  pcl::PointCloud<pcl::PointNormal>::Ptr thin(new pcl::PointCloud<pcl::PointNormal>);
  grid.filter(*thin);
  const double cloud_ms = MsSince(t0);
  t0 = Clock::now();
  pcl::Poisson<pcl::PointNormal> poisson;
  poisson.setDepth(9);
  poisson.setInputCloud(thin);
  pcl::PointCloud<pcl::PointNormal> verts;
  std::vector<pcl::Vertices> polys;
  poisson.reconstruct(verts, polys);
  const double poisson_ms = MsSince(t0);
  core::TriangleMesh pm;
  for (const auto& v : verts) pm.vertices.push_back(v.getVector3fMap());
  for (const auto& f : polys) {
    if (f.vertices.size() == 3) {
      pm.triangles.emplace_back(f.vertices[0], f.vertices[1], f.vertices[2]);
    }
  }
  std::printf("PCL: %zu points (%zu after the voxel grid) in %.0f ms, Poisson depth 9 in %.0f ms\n",
              all->size(), thin->size(), cloud_ms, poisson_ms);
  Print("PCL Poisson (depth 9)", pm, truth, cloud_ms + poisson_ms);
  return 0;
}
