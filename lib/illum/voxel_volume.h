#pragma once
// VoxelVolume: the paper's baseline, a sparse volume of voxel-average radiance: each voxel keeps
// the mean of the samples that fell in it. Hashed, so memory grows with the surface, not the room
// (a stronger baseline than the paper's dense 256^3 volume).

#include <cstdint>
#include <unordered_map>

#include "lib/core/radiance_field.h"
#include "lib/core/surface_sample_set.h"

namespace relume::illum {

class VoxelVolume final : public core::RadianceField {
 public:
  // Throws core::ParamError("voxel_m") unless voxel_m > 0.
  explicit VoxelVolume(double voxel_m);
  void Add(const Eigen::Vector3f& x, const Eigen::Vector3f& L);
  // Every sample of a frame that carries no rejection flag.
  void AddSamples(const core::SurfaceSampleSet& samples);
  bool Query(const Eigen::Vector3f& x, const Eigen::Vector3f& n, Eigen::Vector3f* L) const override;
  size_t MemoryBytes() const override;
  size_t voxels() const { return cells_.size(); }
  double voxel_m() const { return voxel_m_; }

 private:
  struct Cell {
    Eigen::Vector3f sum = Eigen::Vector3f::Zero();
    uint32_t count = 0;
  };
  uint64_t Key(const Eigen::Vector3f& x) const;
  double voxel_m_;
  std::unordered_map<uint64_t, Cell> cells_;
};

}  // namespace relume::illum
