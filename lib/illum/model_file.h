#pragma once
// Learned models on disk, so that a room learned once can be reused, or rescanned only where its
// light changed. Versioned little-endian binary:
//   "RELUMEMD" | u32 version | u64 model count | f64 grid cell (m) | models ... | u64 FNV-1a of all
//   preceding bytes.
// A file that is truncated, corrupt (checksum), of another version, or not a model file is a
// ModelFileError naming the path.

#include <stdexcept>
#include <string>

#include "lib/illum/illumination_learner.h"

namespace relume::illum {

class ModelFileError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

inline constexpr uint32_t kModelFileVersion = 2;  // 2: compact models (float beta, packed P)

void SaveModels(const IlluminationLearner& learner, double grid_cell_m, const std::string& path);
// Restores the saved models into learner (its parameters stay as constructed).
void LoadModels(const std::string& path, IlluminationLearner* learner);

}  // namespace relume::illum
