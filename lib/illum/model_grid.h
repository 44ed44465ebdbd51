#pragma once
// ModelGrid: the neighbour index over model centres, a hashed uniform grid. A model is entered in
// every cell its support sphere overlaps, so a query reads the one cell its point falls in: no
// search radius, no 27-cell walk. Insertion is O(cells touched) while learning goes on. A cell
// is known by the upper 32 bits of a 64-bit hash of its indices: two cells that share them share
// one list (about one pair in a room of 10^5 cells). That costs nothing but candidates: every
// candidate is still weighed, and a model is never listed twice in a list (InsertBox). (FLANN's
// incremental kd-tree was measured against it: bench/index_bench.)
//
// The table is open addressing with linear probing, 8 bytes a slot, the lists in a deque: a
// lookup is one probe into one flat array, where std::unordered_map took a bucket, a node
// before it and the node (the neighbour pass's hash lookups were a third of its time), and a
// list stays where it is as the table grows, so a caller may hold its pointer across
// insertions.

#include <algorithm>
#include <cstdint>
#include <deque>
#include <vector>

#include <Eigen/Core>

namespace relume::illum {

class ModelGrid {
 public:
  explicit ModelGrid(double cell_m);
  ModelGrid(const ModelGrid& other);  // a snapshot's copy-on-write
  ModelGrid& operator=(const ModelGrid&) = delete;
  double cell_m() const { return cell_m_; }

  // Enters the model in every cell its support's bounding box overlaps: a sphere of radius_m ...
  void Insert(uint32_t id, const Eigen::Vector3d& centre, double radius_m);
  // ... or, tighter, a disc (tangent radius, half thickness along the normal): the support of a
  // gated local model. On an axis-aligned wall its box is one cell thick, not three.
  // `fresh`: the model is listed in no cell yet, so no cell needs the duplicate scan.
  void InsertDisc(uint32_t id, const Eigen::Vector3d& centre, const Eigen::Vector3d& normal,
                  double radius_m, double half_thickness_m, bool fresh = false);
  // Every listed id i becomes new_id[i], or leaves its lists where new_id[i] is kRemoved (or i
  // is past new_id): models removed, and the rest numbered anew, without rebuilding the index.
  // Each list keeps its order and its capacity; a cell left empty stays, for models to come.
  static constexpr uint32_t kRemoved = UINT32_MAX;
  void Renumber(const std::vector<uint32_t>& new_id);
  // How many cells InsertDisc would list a model in, with these arguments.
  size_t DiscCells(const Eigen::Vector3d& centre, const Eigen::Vector3d& normal, double radius_m,
                   double half_thickness_m) const;
  // Models whose support may contain x; null when none.
  const std::vector<uint32_t>* Candidates(const Eigen::Vector3d& x) const;
  // The same in two steps, so that a caller walking neighbouring pixels looks a cell up once.
  struct Cell {
    int64_t ix = INT64_MIN, iy = 0, iz = 0;
    bool operator==(const Cell& o) const { return ix == o.ix && iy == o.iy && iz == o.iz; }
  };
  Cell CellOf(const Eigen::Vector3d& x) const {
    return {CellIndex(x.x() * per_cell_m_), CellIndex(x.y() * per_cell_m_),
            CellIndex(x.z() * per_cell_m_)};
  }
  const std::vector<uint32_t>* Candidates(const Cell& c) const;
  size_t cells() const { return lists_.size(); }
  size_t entries() const { return entries_; }
  size_t MemoryBytes() const;

 private:
  // floor(cells), clamped, so that a point far beyond any room (which the model file's and the
  // learner's checks keep out, but a mesh could bring in) lands in an edge cell instead of
  // overflowing the cast (undefined) or making a box loop unbounded; NaN lands in the lowest.
  // Inline, without libm's floor: the neighbour pass asks for a cell per sample.
  static int64_t CellIndex(double cells) {
    constexpr double kLimit = 4.0e15;  // within double's exact integers, far beyond any room
    const double c = std::max(-kLimit, std::min(cells, kLimit));
    const int64_t toward_zero = static_cast<int64_t>(c);
    return toward_zero - (static_cast<double>(toward_zero) > c);
  }
  uint64_t Key(int64_t ix, int64_t iy, int64_t iz) const;
  void InsertBox(uint32_t id, const Eigen::Vector3d& lo, const Eigen::Vector3d& hi, bool fresh);
  // Eight bytes: the key's upper half, which also places the slot (Home takes the key's top
  // bits, and the table has at most 2^32 slots), so the table regrows from the tags alone.
  struct Slot {
    uint32_t tag = 0;   // key >> 32
    uint32_t list = 0;  // index into lists_ plus one; 0: empty
  };
  size_t Home(uint64_t key) const;
  const std::vector<uint32_t>* Find(uint64_t key) const;
  std::vector<uint32_t>& FindOrAdd(uint64_t key);
  double cell_m_;
  // Cells are found by multiplying by it, in CellOf and InsertBox alike: a point inside a box
  // then falls in one of the box's cells, since both round the same monotone product.
  double per_cell_m_;
  std::vector<Slot> table_;  // a power of two, at most half full
  int shift_;                // 64 - log2(table_.size())
  std::deque<std::vector<uint32_t>> lists_;
  size_t entries_ = 0;
  size_t id_capacity_ = 0;  // the lists' capacities, summed
};

}  // namespace relume::illum
