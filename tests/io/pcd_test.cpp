// `relume export` writes PCD that PCL's own reader loads: read back through pcl::io::loadPCDFile
// as pcl::PointXYZRGBNormal, the points, normals and colours against the model file they came
// from.
#include <cmath>
#include <filesystem>

#include <gtest/gtest.h>
#include <pcl/io/pcd_io.h>
#include <pcl/point_types.h>

#include "apps/relume/export.h"
#include "lib/core/camera_response.h"
#include "lib/illum/illumination_learner.h"
#include "lib/illum/model_file.h"
#include "lib/illum/sample_batch_view.h"
#include "lib/io/pcd_file.h"

namespace relume {
namespace {

namespace fs = std::filesystem;

// A learner fed a lit plane: models with different radiance, bandwidths and counts.
illum::IlluminationLearner LearnedPlane() {
  illum::IlluminationLearner learner;
  for (int frame = 0; frame < 3; ++frame) {
    core::SurfaceSampleSet s;
    s.image_width = 64, s.image_height = 48, s.focal_px = 50;
    s.camera_centre_world = {0, 0, 2};
    for (int v = 0; v < 48; ++v) {
      for (int u = 0; u < 64; ++u) {
        const float x = (u - 32) * 0.04f, y = (v - 24) * 0.04f;
        s.position_world.emplace_back(x, y, 0);
        s.normal_world.emplace_back(0, 0, 1);
        s.radiance_linear.emplace_back(0.2f + 0.1f * x, 0.5f, 0.3f + 0.05f * y);
        s.pixel_index.push_back(static_cast<uint32_t>(v * 64 + u));
        s.flags.push_back(0);
      }
    }
    learner.LearnFrame(illum::BatchView(s));
  }
  return learner;
}

TEST(PcdExport, ModelsReadBackThroughPclsOwnReader) {
  const fs::path dir = fs::temp_directory_path() / "relume_pcd_test";
  fs::create_directories(dir);
  const illum::IlluminationLearner learner = LearnedPlane();
  ASSERT_GT(learner.models(), 100u);
  illum::SaveModels(learner, 0.1, (dir / "models.bin").string());
  cli::ExportOptions o;
  o.models = (dir / "models.bin").string();
  o.out = (dir / "models.pcd").string();
  ASSERT_EQ(cli::Export(o), 0);

  pcl::PointCloud<pcl::PointXYZRGBNormal> cloud;
  ASSERT_EQ(pcl::io::loadPCDFile(o.out, cloud), 0);
  ASSERT_EQ(cloud.size(), learner.models());
  for (size_t i = 0; i < cloud.size(); ++i) {
    const illum::LocalModel& m = learner.model(i);
    const auto& q = cloud[i];
    EXPECT_NEAR(q.x, m.x_c.x(), 1e-6);
    EXPECT_NEAR(q.y, m.x_c.y(), 1e-6);
    EXPECT_NEAR(q.z, m.x_c.z(), 1e-6);
    EXPECT_NEAR(q.normal_z, m.N_c.z(), 1e-6);
    const Eigen::Vector3d L = m.Intercept();
    EXPECT_EQ(q.r, std::lround(255 * core::SrgbEncode(std::clamp(L.x(), 0.0, 1.0)))) << i;
    EXPECT_EQ(q.g, std::lround(255 * core::SrgbEncode(std::clamp(L.y(), 0.0, 1.0)))) << i;
    EXPECT_EQ(q.b, std::lround(255 * core::SrgbEncode(std::clamp(L.z(), 0.0, 1.0)))) << i;
  }
  // relume's own fields: the exact radiance, the bandwidth and the sample count.
  const auto points = io::LoadPcd(o.out);
  ASSERT_EQ(points.size(), learner.models());
  for (size_t i = 0; i < points.size(); ++i) {
    const illum::LocalModel& m = learner.model(i);
    EXPECT_FLOAT_EQ(points[i].radiance_rgb.x(), static_cast<float>(m.Intercept().x()));
    EXPECT_FLOAT_EQ(points[i].bandwidth_m, m.b);
    EXPECT_EQ(points[i].samples, static_cast<float>(m.rls.updates));
  }
}

TEST(PcdExport, MeshVerticesWithTheirNormals) {
  const fs::path dir = fs::temp_directory_path() / "relume_pcd_test";
  fs::create_directories(dir);
  const std::string ply = (dir / "room.ply").string();
  cli::ExportOptions o;
  o.mesh = std::string(RELUME_SOURCE_DIR) + "/launch/default_scene/room.ply";
  o.out = (dir / "room.pcd").string();
  ASSERT_EQ(cli::Export(o), 0);
  pcl::PointCloud<pcl::PointXYZRGBNormal> cloud;
  ASSERT_EQ(pcl::io::loadPCDFile(o.out, cloud), 0);
  EXPECT_GT(cloud.size(), 8u);
  for (const auto& q : cloud) {
    EXPECT_NEAR(std::hypot(q.normal_x, q.normal_y, q.normal_z), 1.0, 1e-5);
  }
}

TEST(PcdExport, BadInputIsNamed) {
  cli::ExportOptions o;
  o.out = (fs::temp_directory_path() / "relume_pcd_bad.pcd").string();
  EXPECT_EQ(cli::Export(o), 2);  // no source
  o.models = "/nonexistent/models.bin";
  EXPECT_EQ(cli::Export(o), 2);
  o.models.clear();
  o.mesh = std::string(RELUME_SOURCE_DIR) + "/launch/default_scene/room.ply";
  o.out = "/nonexistent/dir/x.pcd";
  EXPECT_EQ(cli::Export(o), 1);
  EXPECT_THROW(io::LoadPcd("/nonexistent.pcd"), std::runtime_error);
}

}  // namespace
}  // namespace relume
