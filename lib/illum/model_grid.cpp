#include "lib/illum/model_grid.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>

namespace relume::illum {

ModelGrid::ModelGrid(double cell_m) : cell_m_(cell_m) {
  if (!(cell_m > 0) || !std::isfinite(cell_m))
    throw std::invalid_argument("ModelGrid: cell size must be > 0");
}

uint64_t ModelGrid::Key(int64_t ix, int64_t iy, int64_t iz) const {
  // Large odd multipliers spread neighbouring cells over the table (Teschner et al. 2003).
  return static_cast<uint64_t>(ix) * 0x9E3779B97F4A7C15ULL ^
         static_cast<uint64_t>(iy) * 0xC2B2AE3D27D4EB4FULL ^
         static_cast<uint64_t>(iz) * 0x165667B19E3779F9ULL;
}

void ModelGrid::Insert(uint32_t id, const Eigen::Vector3d& c, double r) {
  InsertBox(id, c.array() - r, c.array() + r, false);
}

void ModelGrid::InsertDisc(uint32_t id, const Eigen::Vector3d& c, const Eigen::Vector3d& n,
                           double r, double d, bool fresh) {
  Eigen::Vector3d e;
  for (int i = 0; i < 3; ++i) {
    e[i] = r * std::sqrt(std::max(0.0, 1.0 - n[i] * n[i])) + d * std::abs(n[i]);
  }
  InsertBox(id, c - e, c + e, fresh);
}

void ModelGrid::InsertBox(uint32_t id, const Eigen::Vector3d& box_lo, const Eigen::Vector3d& box_hi,
                          bool fresh) {
  const Eigen::Vector3d lo = box_lo / cell_m_, hi = box_hi / cell_m_;
  for (int64_t ix = static_cast<int64_t>(std::floor(lo.x()));
       ix <= static_cast<int64_t>(std::floor(hi.x())); ++ix) {
    for (int64_t iy = static_cast<int64_t>(std::floor(lo.y()));
         iy <= static_cast<int64_t>(std::floor(hi.y())); ++iy) {
      for (int64_t iz = static_cast<int64_t>(std::floor(lo.z()));
           iz <= static_cast<int64_t>(std::floor(hi.z())); ++iz) {
        auto& cell = cells_[Key(ix, iy, iz)];
        if (!fresh) {
          // Re-insertion after a bandwidth grew: a model is listed once per cell.
          if (!cell.empty() && cell.back() == id) continue;
          bool present = false;
          for (uint32_t m : cell) present |= m == id;
          if (present) continue;
        }
        cell.push_back(id);
        ++entries_;
      }
    }
  }
}

ModelGrid::Cell ModelGrid::CellOf(const Eigen::Vector3d& x) const {
  return {static_cast<int64_t>(std::floor(x.x() / cell_m_)),
          static_cast<int64_t>(std::floor(x.y() / cell_m_)),
          static_cast<int64_t>(std::floor(x.z() / cell_m_))};
}

const std::vector<uint32_t>* ModelGrid::Candidates(const Cell& c) const {
  auto it = cells_.find(Key(c.ix, c.iy, c.iz));
  return it == cells_.end() ? nullptr : &it->second;
}

const std::vector<uint32_t>* ModelGrid::Candidates(const Eigen::Vector3d& x) const {
  return Candidates(CellOf(x));
}

size_t ModelGrid::MemoryBytes() const {
  // Table buckets, nodes (key, vector header, allocator overhead) and the id lists.
  return cells_.bucket_count() * sizeof(void*) +
         cells_.size() * (sizeof(uint64_t) + sizeof(std::vector<uint32_t>) + 16) +
         entries_ * sizeof(uint32_t);
}

}  // namespace relume::illum
