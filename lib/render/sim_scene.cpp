#include "lib/render/sim_scene.h"

#include <algorithm>
#include <cmath>
#include <filesystem>

#include <yaml-cpp/yaml.h>

#include "lib/geometry/primitive_meshes.h"

namespace relume::render {
namespace {

std::string Where(const std::string& path, const YAML::Node& n) {
  const YAML::Mark m = n.Mark();
  return m.line < 0 ? path : path + ":" + std::to_string(m.line + 1);
}

Eigen::Vector3f Vec3(const YAML::Node& n, const std::string& path, const std::string& ctx,
                     const std::string& field, bool required, Eigen::Vector3f fallback) {
  if (!n) {
    if (required) throw SceneFileError(ctx + ": needs field '" + field + "'");
    return fallback;
  }
  std::vector<float> v;
  try {
    v = n.as<std::vector<float>>();
  } catch (const std::exception&) {
    throw SceneFileError(Where(path, n) + ": " + ctx + ": field '" + field +
                         "' must be a list of 3 numbers");
  }
  if (v.size() != 3 || !std::isfinite(v[0]) || !std::isfinite(v[1]) || !std::isfinite(v[2])) {
    throw SceneFileError(Where(path, n) + ": " + ctx + ": field '" + field +
                         "' must be 3 finite numbers");
  }
  return {v[0], v[1], v[2]};
}

// A part as written, and the file it was written in (for errors).
struct PartNode {
  std::string name, path;
  YAML::Node node;
};

YAML::Node LoadYaml(const std::string& path) {
  if (!std::filesystem::is_regular_file(path)) throw SceneFileError(path + ": no such file");
  try {
    return YAML::LoadFile(path);
  } catch (const YAML::Exception& e) {
    throw SceneFileError(path + ": " + e.what());
  }
}

// The parts of a scene file after its base's: a part named like one of the base's changes the
// fields it gives and keeps the others; any other part is added.
std::vector<PartNode> LoadParts(const std::string& path, int depth) {
  const YAML::Node root = LoadYaml(path);
  if (!root.IsMap()) throw SceneFileError(path + ": expected a map with a list 'parts'");
  std::vector<PartNode> out;
  if (const YAML::Node base = root["base"]) {
    if (depth >= 8) throw SceneFileError(Where(path, base) + ": 'base' nests more than 8 deep");
    if (!base.IsScalar()) throw SceneFileError(Where(path, base) + ": 'base' must be a path");
    std::filesystem::path b = base.as<std::string>();
    if (b.is_relative()) b = std::filesystem::path(path).parent_path() / b;
    try {
      out = LoadParts(b.lexically_normal().string(), depth + 1);
    } catch (const SceneFileError& e) {
      // Which file named the base, as well as what is wrong in it.
      throw SceneFileError(Where(path, base) + ": base: " + e.what());
    }
  }
  const YAML::Node parts = root["parts"];
  if (!parts || !parts.IsSequence() || (parts.size() == 0 && out.empty())) {
    throw SceneFileError(path + ": needs a non-empty list 'parts'");
  }
  for (size_t i = 0; i < parts.size(); ++i) {
    const YAML::Node p = parts[i];
    if (!p.IsMap()) {
      throw SceneFileError(Where(path, p) + ": part " + std::to_string(i) + " must be a map");
    }
    const std::string name =
        p["name"] ? p["name"].as<std::string>() : "part" + std::to_string(out.size());
    auto same =
        std::find_if(out.begin(), out.end(), [&](const PartNode& q) { return q.name == name; });
    if (same == out.end()) {
      out.push_back({name, path, p});
      continue;
    }
    YAML::Node merged = YAML::Clone(same->node);
    for (const auto& kv : p) merged[kv.first.as<std::string>()] = kv.second;
    // Geometry given here replaces the base's, whichever kind it was.
    if (p["quad"]) merged.remove("box");
    if (p["box"]) merged.remove("quad");
    *same = {name, path, merged};
  }
  return out;
}

}  // namespace

Eigen::Vector3f SimSurface::Albedo(const Eigen::Vector3f& x) const {
  switch (texture) {
    case Texture::kNone:
      return albedo;
    case Texture::kChecker: {
      const long k = static_cast<long>(std::floor(x.x() / texture_size_m + 1e-4f)) +
                     static_cast<long>(std::floor(x.y() / texture_size_m + 1e-4f)) +
                     static_cast<long>(std::floor(x.z() / texture_size_m + 1e-4f));
      return (k & 1) ? albedo2 : albedo;
    }
    case Texture::kStripes: {
      const long k = static_cast<long>(std::floor(x[stripe_axis] / texture_size_m));
      return (k & 1) ? albedo2 : albedo;
    }
  }
  return albedo;
}

static SimScene ReadSimScene(const std::string& scene_path) {
  const std::vector<PartNode> parts = LoadParts(scene_path, 0);
  SimScene s;
  s.source = scene_path;
  s.mesh.source = scene_path;
  for (size_t i = 0; i < parts.size(); ++i) {
    const YAML::Node p = parts[i].node;
    const std::string& path = parts[i].path;
    SimSurface surf;
    surf.name = parts[i].name;
    const std::string ctx = Where(path, p) + ": part '" + surf.name + "'";
    surf.albedo = Vec3(p["albedo"], path, ctx, "albedo", false, surf.albedo);
    surf.emission = Vec3(p["emission"], path, ctx, "emission", false, surf.emission);
    if (surf.albedo.minCoeff() < 0 || surf.albedo.maxCoeff() > 1) {
      throw SceneFileError(ctx + ": field 'albedo' must be in [0, 1]");
    }
    if (surf.emission.minCoeff() < 0) throw SceneFileError(ctx + ": field 'emission' must be >= 0");
    if (const YAML::Node t = p["texture"]) {
      const std::string type = t["type"] ? t["type"].as<std::string>() : "";
      if (type == "checker") {
        surf.texture = SimSurface::Texture::kChecker;
      } else if (type == "stripes") {
        surf.texture = SimSurface::Texture::kStripes;
        const std::string axis = t["axis"] ? t["axis"].as<std::string>() : "x";
        if (axis != "x" && axis != "y" && axis != "z") {
          throw SceneFileError(ctx + ": field 'texture.axis' must be x, y or z");
        }
        surf.stripe_axis = axis[0] - 'x';
      } else {
        throw SceneFileError(ctx + ": field 'texture.type' must be checker or stripes");
      }
      surf.texture_size_m = t["size_m"] ? t["size_m"].as<float>() : 0.25f;
      // A texture cell index must fit a long for any point of the room (and 0.1 mm is finer than
      // any camera sees).
      if (!(surf.texture_size_m >= 1e-4f) || !std::isfinite(surf.texture_size_m))
        throw SceneFileError(ctx + ": field 'texture.size_m' must be >= 0.0001 (m)");
      surf.albedo2 = Vec3(t["albedo2"], path, ctx, "texture.albedo2", true, {});
    }
    const int first_vertex = static_cast<int>(s.mesh.vertices.size());
    const size_t first_tri = s.mesh.triangles.size();
    if (const YAML::Node q = p["quad"]) {
      const Eigen::Vector3f c = Vec3(q["corner_m"], path, ctx, "quad.corner_m", true, {});
      const Eigen::Vector3f u = Vec3(q["edge_u_m"], path, ctx, "quad.edge_u_m", true, {});
      const Eigen::Vector3f v = Vec3(q["edge_v_m"], path, ctx, "quad.edge_v_m", true, {});
      if (u.cross(v).norm() <= 0) throw SceneFileError(ctx + ": quad edges are parallel");
      for (const auto& x :
           {c, Eigen::Vector3f(c + u), Eigen::Vector3f(c + u + v), Eigen::Vector3f(c + v)}) {
        s.mesh.vertices.push_back(x);
      }
      s.mesh.triangles.emplace_back(first_vertex, first_vertex + 1, first_vertex + 2);
      s.mesh.triangles.emplace_back(first_vertex, first_vertex + 2, first_vertex + 3);
    } else if (const YAML::Node b = p["box"]) {
      const Eigen::Vector3f lo = Vec3(b["min_m"], path, ctx, "box.min_m", true, {});
      const Eigen::Vector3f hi = Vec3(b["max_m"], path, ctx, "box.max_m", true, {});
      if ((hi - lo).minCoeff() <= 0) throw SceneFileError(ctx + ": box needs max_m > min_m");
      geometry::AddBox(&s.mesh, lo, hi);
      if (b["inward"] && b["inward"].as<bool>()) {
        for (size_t t = first_tri; t < s.mesh.triangles.size(); ++t) {
          std::swap(s.mesh.triangles[t][1], s.mesh.triangles[t][2]);
        }
      }
    } else {
      throw SceneFileError(ctx + ": needs 'quad' or 'box'");
    }
    s.triangle_part.resize(s.mesh.triangles.size(), static_cast<uint32_t>(i));
    s.parts.push_back(surf);
  }
  return s;
}

SimScene LoadSimScene(const std::string& scene_path) {
  // Whatever a parser throws that the checks did not anticipate still names the file.
  try {
    return ReadSimScene(scene_path);
  } catch (const SceneFileError&) {
    throw;
  } catch (const std::exception& e) {
    throw SceneFileError(scene_path + ": " + e.what());
  }
}

}  // namespace relume::render
