// `relume fuse` and launch/fuse_learn.yaml on a recorded synthetic scan of a known room: the mesh
// against the truth, learning without a prior mesh, and each way a scan cannot be fused, named
// before anything is allocated.
#include <filesystem>
#include <fstream>

#include <unistd.h>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "apps/relume/cli.h"
#include "lib/geometry/mesh_io.h"
#include "lib/illum/illumination_learner.h"
#include "lib/illum/model_file.h"
#include "lib/io/tum_writer.h"
#include "tests/geometry/scenes.h"

namespace relume::cli {
namespace {

namespace fs = std::filesystem;

int RunCli(std::vector<std::string> words, std::string* err, std::string* out = nullptr) {
  std::vector<char*> argv;
  words.insert(words.begin(), "relume");
  for (auto& w : words) argv.push_back(w.data());
  testing::internal::CaptureStderr();
  testing::internal::CaptureStdout();
  const int rc = RelumeMain(static_cast<int>(argv.size()), argv.data());
  *err = testing::internal::GetCapturedStderr();
  const std::string o = testing::internal::GetCapturedStdout();
  if (out) *out = o;
  return rc;
}

enum class Scan { kGood, kNoDepth, kNoPoses };

// 16 frames turning round the furnished test room, exact depth, a colour ramp.
fs::path WriteScan(const std::string& name, Scan kind) {
  // Per process and per test: ctest runs these tests side by side.
  const fs::path root =
      fs::temp_directory_path() / ("relume_fuse_test_" + std::to_string(::getpid())) / name;
  fs::remove_all(root);
  io::TumWriter writer(root.string());
  core::CameraCalibration c;
  c.intrinsics = {160, 120, 131.25, 131.25, 79.5, 59.5, {}};
  writer.WriteCalibration(c);
  const core::TriangleMesh room = test::FurnishedRoom();
  geometry::SaveMeshPly(room, (root / "truth.ply").string());
  const auto scene = geometry::MakeMeshScene(room);
  const geometry::PixelRayTable table(c.intrinsics);
  for (int i = 0; i < 16; ++i) {
    const Eigen::Isometry3d T = test::LookFrom({0.3, -0.2, 1.5}, i * M_PI / 8, i % 2 ? -0.5 : 0.1);
    cv::Mat depth = kind == Scan::kNoDepth ? cv::Mat(120, 160, CV_16UC1, cv::Scalar(0))
                                           : test::RenderDepth(*scene, table, T);
    cv::Mat color(120, 160, CV_8UC3);
    for (int v = 0; v < 120; ++v) color.row(v).setTo(cv::Scalar(60, 100 + v, 150));
    const int64_t t = 1'000'000'000 + int64_t{i} * 33'333'333;
    writer.WriteFrame(t, color, depth);
    if (kind != Scan::kNoPoses) writer.WritePose(t, T);
  }
  return root;
}

TEST(Fuse, MeshOfAScanLiesOnTheRoomAndIsMeasuredAgainstIt) {
  const fs::path root = WriteScan("measured", Scan::kGood);
  std::string err, out;
  const std::string mesh = (root / "fused.ply").string();
  ASSERT_EQ(RunCli({"fuse", "--dataset", root.string(), "--out", mesh, "voxel_m=0.02",
                    "reference=" + (root / "truth.ply").string()},
                   &err, &out),
            0)
      << err;
  const auto j = nlohmann::json::parse(out);
  EXPECT_LT(j["distance_to_reference"]["median_m"].get<double>(), 0.002) << out;
  EXPECT_GT(j["distance_to_reference"]["within_2cm"].get<double>(), 0.97) << out;
  EXPECT_TRUE(fs::exists(mesh + ".json"));
  const core::TriangleMesh m = geometry::LoadMesh(mesh);
  // Simplified: the room's planes are a few large triangles, not voxel-sized ones.
  EXPECT_GT(m.triangles.size(), 12u);
  EXPECT_LT(m.triangles.size(), 20000u);
  EXPECT_NE(err.find("16 frames fused"), std::string::npos) << err;
}

TEST(Fuse, AScanWithNoDepthFailsSayingSo) {
  const fs::path root = WriteScan("no_depth", Scan::kNoDepth);
  std::string err;
  EXPECT_EQ(RunCli({"fuse", "--dataset", root.string(), "--out", (root / "m.ply").string()}, &err),
            1);
  EXPECT_NE(err.find("node 'fusion'"), std::string::npos) << err;
  EXPECT_NE(err.find("no frame was fused"), std::string::npos) << err;
  EXPECT_NE(err.find("16 had no depth reading"), std::string::npos) << err;
  EXPECT_FALSE(fs::exists(root / "m.ply"));
}

TEST(Fuse, AScanWithNoPoseIsRefusedBeforeFusing) {
  const fs::path root = WriteScan("no_poses", Scan::kNoPoses);
  std::string err;
  EXPECT_EQ(RunCli({"fuse", "--dataset", root.string(), "--out", (root / "m.ply").string()}, &err),
            2);
  EXPECT_NE(err.find("has a pose"), std::string::npos) << err;
  EXPECT_NE(err.find(root.string()), std::string::npos) << err;
}

TEST(Fuse, AVoxelSizeBeyondTheMemoryIsRefusedBeforeFusing) {
  const fs::path root = WriteScan("memory", Scan::kGood);
  std::string err;
  EXPECT_EQ(RunCli({"fuse", "--dataset", root.string(), "--out", (root / "m.ply").string(),
                    "voxel_m=0.001", "max_memory_mb=200"},
                   &err),
            2);
  EXPECT_NE(err.find("voxel_m=0.001 needs at least"), std::string::npos) << err;
  EXPECT_NE(err.find("over the limit of 200 MB"), std::string::npos) << err;
  EXPECT_EQ(err.find("running"), std::string::npos) << "the graph must not start: " << err;
  EXPECT_EQ(RunCli({"fuse", "--dataset", root.string(), "--out", "x.ply", "voxel_m=-1"}, &err), 2);
  EXPECT_NE(err.find("parameter 'voxel_m'"), std::string::npos) << err;
}

// launch/fuse_learn.yaml: the ray-caster takes each mesh the fusion publishes. Models stay where
// they were made when the mesh is replaced: learning the scan with the mesh growing under it
// gives about the models that learning it on the final mesh gives, all on the room's surface.
TEST(FuseLearn, LearnsWithTheMeshGrowingUnderItAndTheModelsKeepTheirPlace) {
  const fs::path root = WriteScan("learn", Scan::kGood);
  const fs::path out = root / "fuse_learn";
  fs::remove_all(out);
  std::string err;
  ASSERT_EQ(RunCli({"run", std::string(RELUME_SOURCE_DIR) + "/launch/fuse_learn.yaml",
                    "dataset=" + root.string(), "out=" + out.string(), "voxel_m=0.02",
                    "publish_every=4", "feedback_every=0", "--stats", ""},
                   &err),
            0)
      << err;
  EXPECT_NE(err.find("meshes taken"), std::string::npos) << err;
  illum::IlluminationLearner growing;
  illum::LoadModels((out / "models.bin").string(), &growing);
  // The same frames learned on the final mesh from the start.
  const fs::path again = root / "learn_final";
  fs::remove_all(again);
  ASSERT_EQ(RunCli({"run", std::string(RELUME_SOURCE_DIR) + "/launch/learn.yaml",
                    "dataset=" + root.string(), "mesh=" + (out / "mesh.ply").string(),
                    "out=" + again.string(), "feedback_every=0", "--stats", ""},
                   &err),
            0)
      << err;
  illum::IlluminationLearner final_mesh;
  illum::LoadModels((again / "models.bin").string(), &final_mesh);
  ASSERT_GT(final_mesh.models(), 1000u);
  // The first frames are learned on a smaller mesh, so fewer models; none is duplicated.
  EXPECT_GT(growing.models(), final_mesh.models() / 2);
  EXPECT_LT(growing.models(), final_mesh.models() * 1.1);
  const auto truth = geometry::MakeMeshScene(test::FurnishedRoom());
  size_t off = 0;
  for (size_t i = 0; i < growing.models(); ++i) {
    const auto& m = growing.model(i);
    const geometry::Hit h =
        truth->Intersect(geometry::Ray{m.x_c.cast<float>() + 0.05f * m.N_c, -m.N_c, 0.0f, 0.1f});
    off += !(h.valid() && std::abs(h.t - 0.05f) < 0.01f);
  }
  EXPECT_LT(off, growing.models() / 100) << "models away from the room's surface";
}

}  // namespace
}  // namespace relume::cli

#ifdef RELUME_HAVE_PCL
#include "lib/io/pcd_file.h"

namespace relume::cli {
namespace {

// `relume export --samples`: the used ray-cast samples of every stride-th frame, on the room.
TEST(Export, RayCastSamplesOfAScanLieOnItsRoom) {
  const fs::path root = WriteScan("export", Scan::kGood);
  std::string err;
  const std::string pcd = (root / "samples.pcd").string();
  ASSERT_EQ(RunCli({"export", "--samples", root.string(), "--room", (root / "truth.ply").string(),
                    "--stride", "4", "--out", pcd},
                   &err),
            0)
      << err;
  const auto points = io::LoadPcd(pcd);
  // 4 of the 16 frames, 160x120 each, nearly every pixel on the room.
  EXPECT_GT(points.size(), 4u * 160 * 120 * 9 / 10);
  EXPECT_LE(points.size(), 4u * 160 * 120);
  const auto truth = geometry::MakeMeshScene(test::FurnishedRoom());
  size_t off = 0;
  for (const auto& p : points) {
    const geometry::Hit h =
        truth->Intersect(geometry::Ray{p.position_m + 0.05f * p.normal, -p.normal, 0.0f, 0.1f});
    off += !(h.valid() && std::abs(h.t - 0.05f) < 0.002f);
    EXPECT_EQ(p.samples, 1.0f);
  }
  EXPECT_EQ(off, 0u);
}

}  // namespace
}  // namespace relume::cli
#endif
