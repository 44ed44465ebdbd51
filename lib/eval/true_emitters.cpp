#include "lib/eval/true_emitters.h"

#include <filesystem>
#include <fstream>

#include <nlohmann/json.hpp>

#include "lib/eval/eval_views.h"

namespace relume::eval {
namespace {

Eigen::Vector3f Vec3(const nlohmann::json& e, const char* key, const std::string& where) {
  const auto it = e.find(key);
  if (it == e.end() || !it->is_array() || it->size() != 3) {
    throw EvalDataError(where + ": field '" + key + "' must be a list of 3 numbers");
  }
  Eigen::Vector3f v;
  for (int i = 0; i < 3; ++i) {
    if (!(*it)[i].is_number()) {
      throw EvalDataError(where + ": field '" + key + "' must be a list of 3 numbers");
    }
    v[i] = (*it)[i].get<float>();
  }
  if (!v.allFinite()) throw EvalDataError(where + ": field '" + key + "' must be finite");
  return v;
}

}  // namespace

std::vector<TrueEmitter> LoadTrueEmitters(const std::string& dataset_dir) {
  const std::filesystem::path path = std::filesystem::path(dataset_dir) / "meta.json";
  std::vector<TrueEmitter> out;
  std::ifstream in(path);
  if (!in) return out;
  nlohmann::json meta;
  try {
    in >> meta;
  } catch (const nlohmann::json::exception& e) {
    throw EvalDataError(path.string() + ": " + e.what());
  }
  if (!meta.is_object() || !meta.contains("emitters")) return out;
  if (!meta["emitters"].is_array()) {
    throw EvalDataError(path.string() + ": field 'emitters' must be a list");
  }
  for (size_t i = 0; i < meta["emitters"].size(); ++i) {
    const auto& e = meta["emitters"][i];
    const std::string where = path.string() + ": emitters[" + std::to_string(i) + "]";
    if (!e.is_object()) throw EvalDataError(where + " must be an object");
    TrueEmitter t;
    t.name = e.value("name", "emitter" + std::to_string(i));
    t.center_m = Vec3(e, "center_m", where);
    t.extent_m = Vec3(e, "extent_m", where);
    t.radiance_rgb = Vec3(e, "radiance_rgb", where);
    out.push_back(t);
  }
  return out;
}

core::EmitterSet WithTrueRadiance(const core::EmitterSet& fitted,
                                  const std::vector<TrueEmitter>& truth, float margin_m,
                                  size_t* matched) {
  core::EmitterSet out = fitted;
  size_t n = 0;
  for (core::Emitter& em : out.emitters) {
    for (const TrueEmitter& t : truth) {
      const Eigen::Vector3f d = (em.centroid_world - t.center_m).cwiseAbs();
      if ((d - 0.5f * t.extent_m).maxCoeff() > margin_m) continue;
      em.radiance_rgb = t.radiance_rgb;
      em.identified = true;
      em.why.clear();
      ++n;
      break;
    }
  }
  if (matched) *matched = n;
  return out;
}

}  // namespace relume::eval
