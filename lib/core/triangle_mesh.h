#pragma once
// TriangleMesh: an indexed triangle list in one frame, metres.

#include <string>
#include <vector>

#include <Eigen/Core>

namespace relume::core {

struct TriangleMesh {
  std::string source;  // file it came from, for messages
  std::vector<Eigen::Vector3f> vertices;
  std::vector<Eigen::Vector3i> triangles;
  // Optional per-vertex linear RGB colour, same length as vertices when present.
  std::vector<Eigen::Vector3f> vertex_colors;
};

}  // namespace relume::core
