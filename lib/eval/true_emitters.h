#pragma once
// The emitters' true radiance of a rendered reference (shared/data/README.md: meta.json,
// `emitters`), for the oracle row of an evaluation only: AR rendered with the emitters the fit
// found, at their true radiance, shows how far the recovery is from the ceiling. Never an input
// to what relume estimates.

#include <string>
#include <vector>

#include <Eigen/Core>

#include "lib/core/emitter.h"

namespace relume::eval {

struct TrueEmitter {
  std::string name;
  Eigen::Vector3f center_m = Eigen::Vector3f::Zero();
  Eigen::Vector3f extent_m = Eigen::Vector3f::Zero();  // axis-aligned rectangle
  Eigen::Vector3f radiance_rgb = Eigen::Vector3f::Zero();
};

// The `emitters` of <dataset>/meta.json; empty where the file or the list is absent. Throws
// EvalDataError (eval_views.h) naming the file and the field on a malformed entry.
std::vector<TrueEmitter> LoadTrueEmitters(const std::string& dataset_dir);

// The fitted set with each emitter's radiance replaced by that of the true emitter whose
// rectangle, grown by margin_m, holds its centroid (then identified); an emitter with none keeps
// its fitted radiance. matched, when given, counts the replaced ones.
core::EmitterSet WithTrueRadiance(const core::EmitterSet& fitted,
                                  const std::vector<TrueEmitter>& truth, float margin_m = 0.1f,
                                  size_t* matched = nullptr);

}  // namespace relume::eval
