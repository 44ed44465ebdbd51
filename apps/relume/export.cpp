#include "apps/relume/export.h"

#include <filesystem>
#include <iostream>
#include <stdexcept>

#include "lib/core/sample_flags.h"
#include "lib/geometry/frame_sampler.h"
#include "lib/geometry/mesh_io.h"
#include "lib/illum/illumination_learner.h"
#include "lib/illum/model_file.h"
#include "lib/io/calibration_io.h"
#include "lib/io/pcd_file.h"
#include "lib/io/rgbd_dataset.h"

namespace relume::cli {
namespace {

namespace fs = std::filesystem;

std::vector<io::CloudPoint> ModelPoints(const std::string& path) {
  illum::IlluminationLearner learner;
  illum::LoadModels(path, &learner);
  std::vector<io::CloudPoint> points(learner.models());
  for (size_t i = 0; i < learner.models(); ++i) {
    const illum::LocalModel& m = learner.model(i);
    points[i].position_m = m.x_c.cast<float>();
    points[i].normal = m.N_c;
    points[i].radiance_rgb = m.Intercept().cast<float>();
    points[i].bandwidth_m = m.b;
    points[i].samples = static_cast<float>(m.rls.updates);
  }
  return points;
}

std::vector<io::CloudPoint> MeshPoints(const std::string& path) {
  const core::TriangleMesh mesh = geometry::LoadMesh(path);
  std::vector<io::CloudPoint> points(mesh.vertices.size());
  for (const auto& t : mesh.triangles) {
    const Eigen::Vector3f& a = mesh.vertices[t[0]];
    // Twice the area times the unit normal: summed, an area-weighted vertex normal.
    const Eigen::Vector3f n = (mesh.vertices[t[1]] - a).cross(mesh.vertices[t[2]] - a);
    for (int c = 0; c < 3; ++c) points[t[c]].normal += n;
  }
  for (size_t i = 0; i < points.size(); ++i) {
    points[i].position_m = mesh.vertices[i];
    const float len = points[i].normal.norm();
    points[i].normal = len > 0 ? Eigen::Vector3f(points[i].normal / len) : Eigen::Vector3f::Zero();
    if (mesh.vertex_colors.size() == mesh.vertices.size()) {
      points[i].radiance_rgb = mesh.vertex_colors[i];
    }
  }
  return points;
}

std::vector<io::CloudPoint> SamplePoints(const std::string& dataset, const std::string& room,
                                         int stride) {
  const io::RgbdDataset ds = io::OpenRgbdDataset(dataset);
  if (ds.calibration_path.empty()) {
    throw std::runtime_error(dataset + " has no calib/camera.yaml");
  }
  const core::CameraCalibration calib = io::LoadCalibration(ds.calibration_path);
  geometry::FrameSampler sampler(
      geometry::LoadMeshScene(room.empty() ? dataset + "/mesh/scene.ply" : room), {});
  std::vector<io::CloudPoint> points;
  for (size_t i = 0; i < ds.frames.size(); i += static_cast<size_t>(stride)) {
    const auto& f = ds.frames[i];
    if (!f.world_from_camera) continue;
    const auto im =
        io::LoadFrameImages(f, ds.layout, calib.intrinsics.width, calib.intrinsics.height);
    const auto s = sampler.Sample(im.color_bgr8, im.depth_raw, calib, *f.world_from_camera);
    for (size_t j = 0; j < s.size(); ++j) {
      if (s.flags[j] & core::kSampleRejectMask) continue;
      io::CloudPoint p;
      p.position_m = s.position_world[j];
      p.normal = s.normal_world[j];
      p.radiance_rgb = s.radiance_linear[j];
      p.samples = 1;
      points.push_back(p);
    }
  }
  return points;
}

}  // namespace

int Export(const ExportOptions& o) {
  const int sources = !o.models.empty() + !o.mesh.empty() + !o.samples.empty();
  if (sources != 1) {
    std::cerr << "relume export: error: give exactly one of --models, --mesh, --samples\n";
    return 2;
  }
  if (o.stride < 1) {
    std::cerr << "relume export: error: --stride must be >= 1\n";
    return 2;
  }
  std::vector<io::CloudPoint> points;
  try {
    if (!o.models.empty()) points = ModelPoints(o.models);
    if (!o.mesh.empty()) points = MeshPoints(o.mesh);
    if (!o.samples.empty()) points = SamplePoints(o.samples, o.room, o.stride);
  } catch (const std::exception& e) {
    std::cerr << "relume export: error: " << e.what() << "\n";
    return 2;
  }
  try {
    io::SavePcd(o.out, points);
  } catch (const std::exception& e) {
    std::cerr << "relume export: error: " << e.what() << "\n";
    return 1;
  }
  std::cerr << "relume export: " << points.size() << " points written to " << o.out << "\n";
  return 0;
}

}  // namespace relume::cli
