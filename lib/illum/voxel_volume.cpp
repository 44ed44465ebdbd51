#include "lib/illum/voxel_volume.h"

#include <cmath>
#include <stdexcept>

#include "lib/core/param_error.h"

namespace relume::illum {

VoxelVolume::VoxelVolume(double voxel_m) : voxel_m_(voxel_m) {
  if (!(voxel_m > 0)) throw core::ParamError("voxel_m", "must be > 0");
}

void VoxelVolume::AddSamples(const core::SurfaceSampleSet& s) {
  for (size_t i = 0; i < s.size(); ++i) {
    if (!(s.flags[i] & core::kSampleRejectMask)) Add(s.position_world[i], s.radiance_linear[i]);
  }
}

uint64_t VoxelVolume::Key(const Eigen::Vector3f& x) const {
  const auto q = [&](float v) {
    return static_cast<uint64_t>(static_cast<int64_t>(std::floor(v / voxel_m_)) & 0x1FFFFF);
  };
  return q(x.x()) | (q(x.y()) << 21) | (q(x.z()) << 42);
}

void VoxelVolume::Add(const Eigen::Vector3f& x, const Eigen::Vector3f& L) {
  if (!x.allFinite() || !L.allFinite()) return;
  Cell& c = cells_[Key(x)];
  c.sum += L;
  ++c.count;
}

bool VoxelVolume::Query(const Eigen::Vector3f& x, const Eigen::Vector3f&,
                        Eigen::Vector3f* L) const {
  auto it = cells_.find(Key(x));
  if (it == cells_.end() || it->second.count == 0) return false;
  *L = it->second.sum / static_cast<float>(it->second.count);
  return true;
}

size_t VoxelVolume::MemoryBytes() const {
  return cells_.bucket_count() * sizeof(void*) +
         cells_.size() * (sizeof(uint64_t) + sizeof(Cell) + 16);
}

}  // namespace relume::illum
