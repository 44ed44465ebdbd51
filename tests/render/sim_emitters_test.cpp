// Emitter recovery through the shipped graph (launch/default.yaml) on sim scenes whose emitters'
// radiance is known: the scene file itself is the answer. Each scene is learned for 40 frames of
// the outward-looking sweep and fitted by the emitter_fitter node; the AR renderer's summary
// lists what it lit its frame with.

#include <algorithm>
#include <array>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <map>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>
#include <yaml-cpp/yaml.h>

#include "lib/geometry/embree_scene.h"
#include "lib/geometry/mesh_io.h"
#include "lib/graph/executor.h"
#include "lib/graph/graph.h"
#include "lib/graph/launch_file.h"
#include "lib/illum/emitter_fit.h"
#include "lib/illum/illumination_learner.h"
#include "lib/illum/model_file.h"
#include "lib/render/sim_scene.h"
#include "tests/geometry/scenes.h"

namespace relume::render {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;

const std::string kLaunch = std::string(RELUME_SOURCE_DIR) + "/launch/";

struct TruePart {
  std::string name;
  Eigen::Vector3f centroid = Eigen::Vector3f::Zero(), emission = Eigen::Vector3f::Zero();
};

std::vector<TruePart> Emitters(const SimScene& s) {
  std::vector<TruePart> out;
  for (size_t p = 0; p < s.parts.size(); ++p) {
    if (!s.parts[p].emissive()) continue;
    TruePart t{s.parts[p].name, Eigen::Vector3f::Zero(), s.parts[p].emission};
    int n = 0;
    for (size_t i = 0; i < s.mesh.triangles.size(); ++i) {
      if (s.triangle_part[i] != p) continue;
      for (int k = 0; k < 3; ++k) t.centroid += s.mesh.vertices[s.mesh.triangles[i][k]], ++n;
    }
    t.centroid /= static_cast<float>(n);
    out.push_back(t);
  }
  return out;
}

Eigen::Vector3f V3(const json& v) {
  return {v[0].get<float>(), v[1].get<float>(), v[2].get<float>()};
}

// The emitters the shipped job recovered in the scene (its ar_summary.json's 'emitters'), with
// camera_params added to its sim_camera's.
json RunScene(const std::string& name, const std::string& scene, const std::string& mesh,
              const std::map<std::string, double>& camera_params = {}) {
  const fs::path out = fs::temp_directory_path() / ("relume_sim_emitters_" + name);
  fs::remove_all(out);
  graph::LaunchDescription launch =
      graph::LoadLaunchFile(kLaunch + "default.yaml", {{"out", out.string()},
                                                       {"scene", scene},
                                                       {"mesh", mesh},
                                                       {"frames", "41"},
                                                       {"learn_frames", "40"}});
  for (graph::NodeEntry& node : launch.nodes) {
    if (node.type != "sim_camera") continue;
    for (const auto& [key, value] : camera_params) node.params[key].value = YAML::Node(value);
  }
  const graph::RunResult r = graph::RunGraph(graph::BuildGraph(launch));
  EXPECT_TRUE(r.ok) << r.error;
  json j;
  std::ifstream(out / "ar_summary.json") >> j;
  EXPECT_TRUE(j.contains("emitters")) << name;
  return j.value("emitters", json::object());
}

// The fitted emitter lying on the true part (nearest centroid, within 0.3 m), or null.
const json* Find(const json& set, const TruePart& t) {
  const json* best = nullptr;
  float best_d = 0.3f;
  for (const json& e : set["emitters"]) {
    const float d = (V3(e["centroid_m"]) - t.centroid).norm();
    if (d < best_d) best_d = d, best = &e;
  }
  return best;
}

void ExpectWithin(const json& set, const TruePart& t, float tolerance) {
  const json* e = Find(set, t);
  ASSERT_NE(e, nullptr) << t.name << " not found";
  EXPECT_TRUE((*e)["identified"].get<bool>()) << t.name << ": " << (*e)["why"];
  const Eigen::Vector3f L = V3((*e)["radiance_rgb"]);
  for (int c = 0; c < 3; ++c) {
    EXPECT_NEAR(L[c] / t.emission[c], 1.0f, tolerance)
        << t.name << " channel " << c << ": " << L.transpose() << " against "
        << t.emission.transpose();
  }
}

TEST(SimEmitters, DefaultRoomsLampAndWindowWithinTwentyPercent) {
  for (const std::string name : {"default", "bright"}) {
    const std::string scene = name == "default" ? kLaunch + "default_scene/scene.yaml"
                                                : kLaunch + "sim_scenes/" + name + ".yaml";
    const json set = RunScene(name, scene, kLaunch + "default_scene/room.ply");
    const std::vector<TruePart> truth = Emitters(LoadSimScene(scene));
    ASSERT_EQ(set["emitters"].size(), truth.size()) << name;
    for (const TruePart& t : truth) ExpectWithin(set, t, 0.2f);
    EXPECT_FALSE(set["unexplained_light"].get<bool>()) << name;
  }
}

// A camera with auto exposure and a drifting white balance, learned with the photometric gain
// (the default): the gain divides the lamp's clipped samples below tau_max, and each channel by a
// gain of its own. The camera starts at exposure 1, which fixes the field's scale at the scene's.
TEST(SimEmitters, AnAutoExposureCameraGivesTheSameEmittersWithinTwentyPercent) {
  const std::string scene = kLaunch + "default_scene/scene.yaml";
  const json set = RunScene("auto_exposure", scene, kLaunch + "default_scene/room.ply",
                            {{"ae_rate", 0.3}, {"ae_target", 0.3}, {"wb_drift", 0.1}});
  const std::vector<TruePart> truth = Emitters(LoadSimScene(scene));
  ASSERT_EQ(set["emitters"].size(), truth.size());
  for (const TruePart& t : truth) ExpectWithin(set, t, 0.2f);
}

// The same room cut sixteen times finer, as a fused mesh cuts its planes: the small triangles
// share their plane's reflectance, and the emitters come out as on the room's own mesh.
TEST(SimEmitters, AFinelyCutMeshGivesTheSameEmittersWithinTwentyPercent) {
  const std::string scene = kLaunch + "default_scene/scene.yaml";
  const fs::path mesh = fs::temp_directory_path() / "relume_sim_emitters_fine_room.ply";
  geometry::SaveMeshPly(test::Subdivided(geometry::LoadMesh(kLaunch + "default_scene/room.ply"), 2),
                        mesh.string());
  const json set = RunScene("fine", scene, mesh.string());
  const std::vector<TruePart> truth = Emitters(LoadSimScene(scene));
  ASSERT_EQ(set["emitters"].size(), truth.size());
  for (const TruePart& t : truth) ExpectWithin(set, t, 0.2f);
}

// Schur elimination, which the fit takes beyond dense_parameters_max parameters (no shipped or
// test mesh has that many planar regions), solves the same problem as the dense normal
// equations: on the models the shipped graph learned of the default scene, both give the same
// radiances, reflectances and identification.
TEST(SimEmitters, SchurEliminationGivesTheDenseNormalEquationsAnswer) {
  const std::string mesh_path = kLaunch + "default_scene/room.ply";
  RunScene("solvers", kLaunch + "default_scene/scene.yaml", mesh_path);
  illum::IlluminationLearner learner;
  illum::LoadModels(
      (fs::temp_directory_path() / "relume_sim_emitters_solvers" / "models.bin").string(),
      &learner);
  const auto field = learner.Snapshot();
  const core::TriangleMesh mesh = geometry::LoadMesh(mesh_path);
  const auto scene = geometry::MakeMeshScene(mesh);
  illum::EmitterFitParams dense, schur;
  schur.dense_parameters_max = 0;
  const core::EmitterSet a = illum::FitEmitters(mesh, *scene, *field, dense);
  const core::EmitterSet b = illum::FitEmitters(mesh, *scene, *field, schur);
  ASSERT_EQ(a.emitters.size(), 2u);
  ASSERT_EQ(b.emitters.size(), a.emitters.size());
  for (size_t k = 0; k < a.emitters.size(); ++k) {
    EXPECT_TRUE(a.emitters[k].identified) << a.emitters[k].why;
    EXPECT_EQ(b.emitters[k].identified, a.emitters[k].identified) << b.emitters[k].why;
    for (int c = 0; c < 3; ++c) {
      EXPECT_NEAR(b.emitters[k].radiance_rgb[c] / a.emitters[k].radiance_rgb[c], 1.0f, 1e-3f)
          << "emitter " << k << " channel " << c << ": " << b.emitters[k].radiance_rgb.transpose()
          << " against " << a.emitters[k].radiance_rgb.transpose();
    }
  }
  for (int c = 0; c < 3; ++c) EXPECT_NEAR(b.median_rho[c], a.median_rho[c], 1e-3f);
}

TEST(SimEmitters, SpotAndPanelOfTenfoldRadianceAreToldApart) {
  const std::string scene = kLaunch + "sim_scenes/spot_and_panel.yaml";
  const json set = RunScene("spot_and_panel", scene, kLaunch + "sim_scenes/spot_and_panel.ply");
  const std::vector<TruePart> truth = Emitters(LoadSimScene(scene));
  ASSERT_EQ(set["emitters"].size(), 3u);
  const TruePart *spot = nullptr, *panel = nullptr;
  for (const TruePart& t : truth) {
    if (t.name == "spot") spot = &t;
    if (t.name == "panel") panel = &t;
    // The panel's blue came out 30 % high while E_u's unseen directions took the mean of the
    // seen ones at full weight (EmitterFitParams::max_unseen_scale).
    ExpectWithin(set, t, 0.2f);
  }
  ASSERT_TRUE(spot && panel);
  const json *s = Find(set, *spot), *p = Find(set, *panel);
  ASSERT_TRUE(s && p);
  ASSERT_NE(s, p);
  const float ratio = V3((*s)["radiance_rgb"]).sum() / V3((*p)["radiance_rgb"]).sum();
  EXPECT_GT(ratio, 7.0f);
  EXPECT_LT(ratio, 14.0f);
}

TEST(SimEmitters, FaintLedIsReportedAsNotIdentified) {
  const std::string scene = kLaunch + "sim_scenes/faint_led.yaml";
  const json set = RunScene("faint_led", scene, kLaunch + "sim_scenes/faint_led.ply");
  for (const TruePart& t : Emitters(LoadSimScene(scene))) {
    if (t.name != "led") {
      ExpectWithin(set, t, 0.2f);
      continue;
    }
    const json* e = Find(set, t);
    ASSERT_NE(e, nullptr) << "the LED saturates the camera: it must be found";
    EXPECT_FALSE((*e)["identified"].get<bool>());
    EXPECT_FALSE((*e)["why"].get<std::string>().empty());
    // Not a guess: what saturation alone says.
    EXPECT_EQ(V3((*e)["radiance_rgb"]), V3((*e)["radiance_lower_rgb"]));
  }
}

TEST(SimEmitters, UnseenLampIsReportedAsUnexplainedLightWhereItShines) {
  const std::string scene = kLaunch + "sim_scenes/hidden_lamp.yaml";
  const json set = RunScene("hidden_lamp", scene, kLaunch + "sim_scenes/hidden_lamp.ply");
  ASSERT_TRUE(set["unexplained_light"].get<bool>()) << set.dump();
  Eigen::Vector3f lamp = Eigen::Vector3f::Zero();
  for (const TruePart& t : Emitters(LoadSimScene(scene))) {
    if (t.name != "cabinet_lamp") continue;
    lamp = t.centroid;
    EXPECT_EQ(Find(set, t), nullptr) << "the camera never saw it";
  }
  const Eigen::Vector3f at = V3(set["unexplained_centroid_m"]);
  EXPECT_LT((at - lamp).head<2>().norm(), 0.6f) << at.transpose();
}

TEST(SimScene, BaseFileIsChangedByNameAndExtended) {
  const fs::path dir = fs::temp_directory_path() / "relume_scene_base";
  fs::create_directories(dir / "sub");
  std::ofstream(dir / "base.yaml")
      << "parts:\n  - name: floor\n    quad: {corner_m: [0, 0, 0], edge_u_m: [1, 0, 0], "
         "edge_v_m: [0, 1, 0]}\n    albedo: [0.5, 0.5, 0.5]\n  - name: lamp\n    quad: "
         "{corner_m: [0, 0, 2], edge_u_m: [0, 1, 0], edge_v_m: [1, 0, 0]}\n    emission: [5, 5, "
         "5]\n";
  std::ofstream(dir / "sub" / "variant.yaml")
      << "base: ../base.yaml\nparts:\n  - name: lamp\n    emission: [9, 8, 7]\n  - name: box\n"
         "    box: {min_m: [0, 0, 0], max_m: [0.1, 0.1, 0.1]}\n";
  const SimScene s = LoadSimScene((dir / "sub" / "variant.yaml").string());
  ASSERT_EQ(s.parts.size(), 3u);
  EXPECT_EQ(s.parts[1].name, "lamp");
  EXPECT_EQ(s.parts[1].emission, Eigen::Vector3f(9, 8, 7));
  EXPECT_EQ(s.parts[1].albedo, Eigen::Vector3f::Constant(0.5f));  // kept: the default
  EXPECT_EQ(s.parts[0].albedo, Eigen::Vector3f::Constant(0.5f));
  EXPECT_EQ(s.mesh.triangles.size(), 2u + 2u + 12u);
  // A file that is its own base is an error that names it, not a hang.
  std::ofstream(dir / "loop.yaml") << "base: loop.yaml\nparts: []\n";
  try {
    LoadSimScene((dir / "loop.yaml").string());
    FAIL() << "no error";
  } catch (const SceneFileError& e) {
    EXPECT_NE(std::string(e.what()).find("loop.yaml"), std::string::npos) << e.what();
  }
}

TEST(SimScene, ShippedSimScenesMatchTheirMeshes) {
  auto centroids = [](const core::TriangleMesh& m) {
    std::vector<std::array<long, 3>> c;
    for (const auto& t : m.triangles) {
      const Eigen::Vector3f x = (m.vertices[t[0]] + m.vertices[t[1]] + m.vertices[t[2]]) / 3;
      c.push_back(
          {std::lround(x.x() * 1e4f), std::lround(x.y() * 1e4f), std::lround(x.z() * 1e4f)});
    }
    std::sort(c.begin(), c.end());
    return c;
  };
  for (const std::string name : {"spot_and_panel", "hidden_lamp", "faint_led"}) {
    const SimScene s = LoadSimScene(kLaunch + "sim_scenes/" + name + ".yaml");
    const core::TriangleMesh ply = geometry::LoadMesh(kLaunch + "sim_scenes/" + name + ".ply");
    EXPECT_EQ(centroids(ply), centroids(s.mesh))
        << "regenerate with: relume sim-mesh launch/sim_scenes/" << name
        << ".yaml launch/sim_scenes/" << name << ".ply";
  }
}

}  // namespace
}  // namespace relume::render
