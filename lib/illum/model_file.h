#pragma once
// Learned models on disk, so that a room learned once can be reused, or rescanned only where its
// light changed. Versioned little-endian binary:
//   "RELUMEMD" | u32 version | u64 model count | f64 grid cell (m) | models ... | u64 FNV-1a of all
//   preceding bytes.
// The checksum catches corruption, not forgery: anyone can recompute it. What defends the learner
// is the validation after it. The file's size must match its count before anything is allocated,
// the grid cell must lie in GridCellRange, and every model must be one the loading learner could
// have made: a finite centre within kMaxModelCoordinateM, unit and orthonormal N_c, t_u, t_v, b in
// [b_min, b_max] and within kMaxModelReachCells cells of its own, P symmetric with eigenvalues in
// (0, p_max], lambda in (0, 1], finite beta, finite non-negative traces. Any failure is a
// ModelFileError naming the path, the model's index and the field.

#include <cstdint>
#include <stdexcept>
#include <string>
#include <vector>

#include "lib/illum/illumination_learner.h"

namespace relume::illum {

class ModelFileError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

inline constexpr uint32_t kModelFileVersion = 2;  // 2: compact models (float beta, packed P)
inline constexpr size_t kModelFileHeaderBytes = 8 + 4 + 8 + 8;
inline constexpr size_t kModelRecordBytes =
    3 * 8 + 9 * 4 + 4 + 6 * 8 + 9 * 4 + 4 + 4 + 4 + 4 + 4 + 4;
// A learner's models reach about three cells from their own (the cell is three support radii of
// the first frame's median bandwidth); a file whose models reach farther would make indexing
// them take time cubic in the ratio.
inline constexpr double kMaxModelReachCells = 16;
// A room's frame may be geo-referenced, but no centre is farther than this (metres).
inline constexpr double kMaxModelCoordinateM = 1e7;

void SaveModels(const IlluminationLearner& learner, double grid_cell_m, const std::string& path);
// Restores the saved models into learner (its parameters stay as constructed, and bound what
// the file may hold).
void LoadModels(const std::string& path, IlluminationLearner* learner);
// The same from bytes already read; name stands for the file in errors.
void LoadModelsFromBytes(const std::vector<uint8_t>& bytes, const std::string& name,
                         IlluminationLearner* learner);
uint64_t ModelFileChecksum(const uint8_t* bytes, size_t n);

}  // namespace relume::illum
