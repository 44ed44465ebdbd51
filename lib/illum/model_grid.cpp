#include "lib/illum/model_grid.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

namespace relume::illum {

ModelGrid::ModelGrid(double cell_m)
    : cell_m_(cell_m), per_cell_m_(1 / cell_m), table_(1024), shift_(64 - 10) {
  if (!(cell_m > 0) || !std::isfinite(cell_m))
    throw std::invalid_argument("ModelGrid: cell size must be > 0");
}

ModelGrid::ModelGrid(const ModelGrid& o)
    : cell_m_(o.cell_m_),
      per_cell_m_(o.per_cell_m_),
      table_(o.table_),
      shift_(o.shift_),
      lists_(o.lists_),
      entries_(o.entries_) {
  for (const auto& l : lists_) id_capacity_ += l.capacity();  // copies hold no slack
}

size_t ModelGrid::Home(uint64_t key) const {
  return static_cast<size_t>(key >> shift_);  // the key is already mixed
}

const std::vector<uint32_t>* ModelGrid::Find(uint64_t key) const {
  const size_t mask = table_.size() - 1;
  for (size_t p = Home(key);; p = (p + 1) & mask) {
    const Slot& s = table_[p];
    if (s.list == 0) return nullptr;
    if (s.tag == static_cast<uint32_t>(key >> 32)) return &lists_[s.list - 1];
  }
}

std::vector<uint32_t>& ModelGrid::FindOrAdd(uint64_t key) {
  if (2 * (lists_.size() + 1) > table_.size()) {
    // Twice the size, every cell re-entered; the lists themselves stay where they are.
    if (shift_ <= 32) throw std::length_error("ModelGrid: more than 2^31 cells");
    std::vector<Slot> old(table_.size() * 2);
    old.swap(table_);
    --shift_;
    const size_t mask = table_.size() - 1;
    for (const Slot& s : old) {
      if (s.list == 0) continue;
      size_t p = Home(static_cast<uint64_t>(s.tag) << 32);
      while (table_[p].list != 0) p = (p + 1) & mask;
      table_[p] = s;
    }
  }
  const size_t mask = table_.size() - 1;
  for (size_t p = Home(key);; p = (p + 1) & mask) {
    Slot& s = table_[p];
    if (s.list != 0 && s.tag == static_cast<uint32_t>(key >> 32)) return lists_[s.list - 1];
    if (s.list == 0) {
      lists_.emplace_back();
      s = {static_cast<uint32_t>(key >> 32), static_cast<uint32_t>(lists_.size())};
      return lists_.back();
    }
  }
}

namespace {
// splitmix64's finaliser: every input bit moves every output bit.
uint64_t Mix(uint64_t z) {
  z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ULL;
  z = (z ^ (z >> 27)) * 0x94D049BB133111EBULL;
  return z ^ (z >> 31);
}
}  // namespace

uint64_t ModelGrid::Key(int64_t ix, int64_t iy, int64_t iz) const {
  // Chained through the mix, so that the tags of distinct cells collide with probability
  // ~2^-32 (the table keeps the upper half), and no structure of the indices makes them. (The
  // XOR of the indices times large odd numbers, after Teschner et al. 2003, collided for 39%
  // of the cells of an 81^3 block, (x, 1, -z) with (x, -1, z) among them: merged lists, and a
  // model listed twice in one, so that a sample was learned twice.)
  return Mix(Mix(Mix(static_cast<uint64_t>(ix)) ^ static_cast<uint64_t>(iy)) ^
             static_cast<uint64_t>(iz));
}

void ModelGrid::Insert(uint32_t id, const Eigen::Vector3d& c, double r) {
  InsertBox(id, c.array() - r, c.array() + r, false);
}

namespace {
// The half widths of a disc's bounding box.
Eigen::Vector3d DiscExtent(const Eigen::Vector3d& n, double r, double d) {
  Eigen::Vector3d e;
  for (int i = 0; i < 3; ++i) {
    e[i] = r * std::sqrt(std::max(0.0, 1.0 - n[i] * n[i])) + d * std::abs(n[i]);
  }
  return e;
}
}  // namespace

void ModelGrid::InsertDisc(uint32_t id, const Eigen::Vector3d& c, const Eigen::Vector3d& n,
                           double r, double d, bool fresh) {
  const Eigen::Vector3d e = DiscExtent(n, r, d);
  InsertBox(id, c - e, c + e, fresh);
}

size_t ModelGrid::DiscCells(const Eigen::Vector3d& c, const Eigen::Vector3d& n, double r,
                            double d) const {
  const Eigen::Vector3d e = DiscExtent(n, r, d);
  const Eigen::Vector3d lo = (c - e) * per_cell_m_, hi = (c + e) * per_cell_m_;
  size_t cells = 1;
  for (int i = 0; i < 3; ++i) cells *= static_cast<size_t>(CellIndex(hi[i]) - CellIndex(lo[i]) + 1);
  return cells;
}

void ModelGrid::InsertBox(uint32_t id, const Eigen::Vector3d& box_lo, const Eigen::Vector3d& box_hi,
                          bool fresh) {
  const Eigen::Vector3d lo = box_lo * per_cell_m_, hi = box_hi * per_cell_m_;
  const int64_t x0 = CellIndex(lo.x()), x1 = CellIndex(hi.x());
  const int64_t y0 = CellIndex(lo.y()), y1 = CellIndex(hi.y());
  const int64_t z0 = CellIndex(lo.z()), z1 = CellIndex(hi.z());
  for (int64_t ix = x0; ix <= x1; ++ix) {
    for (int64_t iy = y0; iy <= y1; ++iy) {
      for (int64_t iz = z0; iz <= z1; ++iz) {
        auto& cell = FindOrAdd(Key(ix, iy, iz));
        // Two cells of the box may share a list (see the header): listed once all the same.
        if (!cell.empty() && cell.back() == id) continue;
        if (!fresh) {
          // Re-insertion after a bandwidth grew: a model is listed once per cell.
          bool present = false;
          for (uint32_t m : cell) present |= m == id;
          if (present) continue;
        }
        const size_t capacity = cell.capacity();
        cell.push_back(id);
        id_capacity_ += cell.capacity() - capacity;
        ++entries_;
      }
    }
  }
}

void ModelGrid::Renumber(const std::vector<uint32_t>& new_id) {
  const size_t lists = lists_.size();
  std::vector<size_t> kept(lists), capacity(lists);
  tbb::parallel_for(tbb::blocked_range<size_t>(0, lists, 1024), [&](const auto& r) {
    for (size_t c = r.begin(); c != r.end(); ++c) {
      std::vector<uint32_t>& list = lists_[c];
      size_t w = 0;
      for (uint32_t id : list) {
        const uint32_t n = id < new_id.size() ? new_id[id] : kRemoved;
        list[w] = n;
        w += n != kRemoved;
      }
      list.resize(w);
      // A list that lost much of itself gives its room back, as a rebuild would: the memory
      // budget counts it.
      if (list.capacity() > w + w / 2 + 4) list.shrink_to_fit();
      kept[c] = w;
      capacity[c] = list.capacity();
    }
  });
  entries_ = id_capacity_ = 0;
  for (size_t c = 0; c < lists; ++c) entries_ += kept[c], id_capacity_ += capacity[c];
}

const std::vector<uint32_t>* ModelGrid::Candidates(const Cell& c) const {
  return Find(Key(c.ix, c.iy, c.iz));
}

const std::vector<uint32_t>* ModelGrid::Candidates(const Eigen::Vector3d& x) const {
  return Candidates(CellOf(x));
}

size_t ModelGrid::MemoryBytes() const {
  // The table, the list headers and the id lists (with their unused capacity). The table is
  // counted at four slots a cell, the most it holds once past its first size (it doubles when
  // half full): counted as it is held, each doubling would jump by its size at once (2 MB for
  // room_a's), past a memory budget that new models had been sized to fill.
  const size_t slots = std::max(table_.capacity(), 4 * lists_.size());
  return slots * sizeof(Slot) + lists_.size() * sizeof(std::vector<uint32_t>) +
         id_capacity_ * sizeof(uint32_t);
}

}  // namespace relume::illum
