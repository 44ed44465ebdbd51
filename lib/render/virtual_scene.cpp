#include "lib/render/virtual_scene.h"

#include <filesystem>
#include <fstream>

#include <yaml-cpp/yaml.h>
#include <nlohmann/json.hpp>

#include "lib/geometry/mesh_io.h"
#include "lib/geometry/primitive_meshes.h"

namespace relume::render {
namespace {

namespace fs = std::filesystem;

std::string Where(const std::string& path, const YAML::Node& n) {
  const YAML::Mark m = n.Mark();
  if (m.line < 0) return path;
  return path + ":" + std::to_string(m.line + 1) + ":" + std::to_string(m.column + 1);
}

template <class F>
auto Field(const std::string& context, const std::string& field, F&& f) {
  try {
    return f();
  } catch (const SceneFileError&) {
    throw;
  } catch (const std::exception& e) {
    throw SceneFileError(context + ": field '" + field + "': " + e.what());
  }
}

Eigen::Vector3f Rgb(const std::vector<double>& v, const std::string& context,
                    const std::string& field) {
  if (v.size() != 3) throw SceneFileError(context + ": field '" + field + "' needs 3 values");
  Eigen::Vector3f c(static_cast<float>(v[0]), static_cast<float>(v[1]), static_cast<float>(v[2]));
  if (!c.allFinite() || c.minCoeff() < 0 || c.maxCoeff() > 1) {
    throw SceneFileError(context + ": field '" + field + "' must be finite and in [0, 1]");
  }
  return c;
}

core::MaterialType ParseType(const std::string& s, const std::string& context) {
  if (s == "diffuse") return core::MaterialType::kDiffuse;
  if (s == "mirror") return core::MaterialType::kMirror;
  if (s == "glossy") return core::MaterialType::kGlossy;
  throw SceneFileError(context + ": field 'material.type' is '" + s +
                       "'; expected diffuse, mirror or glossy");
}

void CheckMaterial(const core::Material& m, const std::string& context) {
  if (!(m.roughness >= 0 && m.roughness <= 1)) {
    throw SceneFileError(context + ": field 'material.roughness' must be in [0, 1]");
  }
  if (!(m.metallic >= 0 && m.metallic <= 1)) {
    throw SceneFileError(context + ": field 'material.metallic' must be in [0, 1]");
  }
}

std::shared_ptr<const core::TriangleMesh> LoadObjectMesh(const fs::path& dir,
                                                         const std::string& file,
                                                         const std::string& context) {
  const fs::path p = fs::path(file).is_absolute() ? fs::path(file) : dir / file;
  try {
    return std::make_shared<const core::TriangleMesh>(geometry::LoadMesh(p.string()));
  } catch (const std::exception& e) {
    throw SceneFileError(context + ": field 'mesh': " + e.what());
  }
}

std::vector<core::VirtualObject> LoadJson(const std::string& path) {
  std::ifstream in(path);
  nlohmann::json j;
  try {
    in >> j;
  } catch (const std::exception& e) {
    throw SceneFileError(path + ": not valid JSON: " + e.what());
  }
  if (!j.is_array()) throw SceneFileError(path + ": expected a list of objects");
  std::vector<core::VirtualObject> out;
  const fs::path dir = fs::path(path).parent_path();
  for (size_t i = 0; i < j.size(); ++i) {
    const auto& o = j[i];
    std::string ctx = path + ": object " + std::to_string(i);
    core::VirtualObject v;
    v.name = Field(ctx, "name", [&] { return o.at("name").get<std::string>(); });
    ctx += " ('" + v.name + "')";
    const std::string frame = o.value("frame", std::string("world"));
    if (frame != "world") throw SceneFileError(ctx + ": field 'frame' must be 'world'");
    const std::string mesh = Field(ctx, "mesh", [&] { return o.at("mesh").get<std::string>(); });
    v.mesh = LoadObjectMesh(dir, mesh, ctx);
    const auto& m = Field(ctx, "material", [&] { return o.at("material"); });
    v.material.type = ParseType(
        Field(ctx, "material.type", [&] { return m.at("type").get<std::string>(); }), ctx);
    v.material.albedo = Rgb(
        Field(ctx, "material.albedo", [&] { return m.at("albedo").get<std::vector<double>>(); }),
        ctx, "material.albedo");
    if (v.material.type == core::MaterialType::kGlossy) {
      const std::string dist = m.value("distribution", std::string("ggx"));
      if (dist != "ggx") {
        throw SceneFileError(ctx + ": field 'material.distribution' is '" + dist +
                             "'; only ggx is supported");
      }
      v.material.roughness =
          Field(ctx, "material.roughness", [&] { return m.at("roughness").get<float>(); });
      v.material.metallic = m.value("metallic", 1.0f);
    }
    CheckMaterial(v.material, ctx);
    out.push_back(std::move(v));
  }
  return out;
}

std::vector<double> Vec(const YAML::Node& n, size_t size, const std::string& path,
                        const std::string& field, std::vector<double> fallback) {
  if (!n) return fallback;
  std::vector<double> v;
  try {
    v = n.as<std::vector<double>>();
  } catch (const std::exception&) {
    throw SceneFileError(Where(path, n) + ": field '" + field + "' must be a list of numbers");
  }
  if (v.size() != size) {
    throw SceneFileError(Where(path, n) + ": field '" + field + "' needs " + std::to_string(size) +
                         " values");
  }
  for (double x : v) {
    if (!std::isfinite(x)) {
      throw SceneFileError(Where(path, n) + ": field '" + field + "' must be finite");
    }
  }
  return v;
}

double Num(const YAML::Node& n, const std::string& path, const std::string& field,
           double fallback) {
  if (!n) return fallback;
  double v;
  try {
    v = n.as<double>();
  } catch (const std::exception&) {
    throw SceneFileError(Where(path, n) + ": field '" + field + "' must be a number");
  }
  if (!std::isfinite(v))
    throw SceneFileError(Where(path, n) + ": field '" + field + "' is not finite");
  return v;
}

std::vector<core::VirtualObject> LoadYaml(const std::string& path) {
  YAML::Node root;
  try {
    root = YAML::LoadFile(path);
  } catch (const YAML::Exception& e) {
    throw SceneFileError(path + ": " + e.what());
  }
  if (!root.IsMap()) throw SceneFileError(path + ": expected a map with a list 'objects'");
  const YAML::Node objects = root["objects"];
  if (!objects || !objects.IsSequence()) {
    throw SceneFileError(path + ": needs a list 'objects'");
  }
  const fs::path dir = fs::path(path).parent_path();
  std::vector<core::VirtualObject> out;
  for (size_t i = 0; i < objects.size(); ++i) {
    const YAML::Node o = objects[i];
    std::string ctx = Where(path, o) + ": object " + std::to_string(i);
    core::VirtualObject v;
    v.name = o["name"] ? o["name"].as<std::string>() : "object" + std::to_string(i);
    ctx += " ('" + v.name + "')";
    if (o["mesh"] && o["primitive"]) {
      throw SceneFileError(ctx + ": give 'mesh' or 'primitive', not both");
    }
    if (o["mesh"]) {
      v.mesh = LoadObjectMesh(dir, o["mesh"].as<std::string>(), ctx);
    } else if (const YAML::Node p = o["primitive"]) {
      if (const YAML::Node s = p["sphere"]) {
        const double r = Num(s["radius_m"], path, "primitive.sphere.radius_m", 0.1);
        const double seg = Num(s["segments"], path, "primitive.sphere.segments", 48);
        if (!(r > 0) || seg < 8) {
          throw SceneFileError(ctx + ": primitive.sphere needs radius_m > 0, segments >= 8");
        }
        v.mesh = std::make_shared<const core::TriangleMesh>(geometry::UvSphere(
            Eigen::Vector3f::Zero(), static_cast<float>(r), static_cast<int>(seg)));
      } else if (const YAML::Node b = p["box"]) {
        const auto sz = Vec(b["size_m"], 3, path, "primitive.box.size_m", {0.1, 0.1, 0.1});
        const Eigen::Vector3f h(static_cast<float>(sz[0] / 2), static_cast<float>(sz[1] / 2),
                                static_cast<float>(sz[2] / 2));
        if (h.minCoeff() <= 0) throw SceneFileError(ctx + ": primitive.box.size_m must be > 0");
        auto m = std::make_shared<core::TriangleMesh>();
        geometry::AddBox(m.get(), -h, h);
        v.mesh = m;
      } else {
        throw SceneFileError(Where(path, p) + ": field 'primitive' must be sphere or box");
      }
    } else {
      throw SceneFileError(ctx + ": needs 'mesh' or 'primitive'");
    }
    const auto t = Vec(o["translation_m"], 3, path, "translation_m", {0, 0, 0});
    const auto rpy = Vec(o["rotation_rpy_deg"], 3, path, "rotation_rpy_deg", {0, 0, 0});
    const double scale = Num(o["scale"], path, "scale", 1.0);
    if (!(scale > 0)) throw SceneFileError(ctx + ": field 'scale' must be > 0");
    const double d2r = M_PI / 180.0;
    v.world_from_object.linear() = (Eigen::AngleAxisd(rpy[2] * d2r, Eigen::Vector3d::UnitZ()) *
                                    Eigen::AngleAxisd(rpy[1] * d2r, Eigen::Vector3d::UnitY()) *
                                    Eigen::AngleAxisd(rpy[0] * d2r, Eigen::Vector3d::UnitX()))
                                       .toRotationMatrix() *
                                   scale;
    v.world_from_object.translation() = Eigen::Vector3d(t[0], t[1], t[2]);
    const YAML::Node m = o["material"];
    if (!m) throw SceneFileError(ctx + ": needs 'material'");
    v.material.type = ParseType(m["type"] ? m["type"].as<std::string>() : "", ctx);
    v.material.albedo =
        Rgb(Vec(m["albedo"], 3, path, "material.albedo", {0.8, 0.8, 0.8}), ctx, "material.albedo");
    v.material.roughness = static_cast<float>(Num(m["roughness"], path, "material.roughness", 0.5));
    v.material.metallic = static_cast<float>(Num(m["metallic"], path, "material.metallic", 0.0));
    CheckMaterial(v.material, ctx);
    out.push_back(std::move(v));
  }
  return out;
}

}  // namespace

std::vector<core::VirtualObject> LoadVirtualScene(const std::string& path) {
  if (!fs::is_regular_file(path)) throw SceneFileError(path + ": no such file");
  const std::string ext = fs::path(path).extension().string();
  // Whatever a parser throws that the checks above did not anticipate still names the file.
  try {
    if (ext == ".json") return LoadJson(path);
    if (ext == ".yaml" || ext == ".yml") return LoadYaml(path);
  } catch (const SceneFileError&) {
    throw;
  } catch (const std::exception& e) {
    throw SceneFileError(path + ": " + e.what());
  }
  throw SceneFileError(path + ": unknown scene format '" + ext + "' (expected .yaml or .json)");
}

core::TriangleMesh WorldMesh(const core::VirtualObject& object) {
  core::TriangleMesh m = *object.mesh;
  const Eigen::Isometry3f T = object.world_from_object.cast<float>();
  for (auto& v : m.vertices) v = T * v;
  return m;
}

}  // namespace relume::render
