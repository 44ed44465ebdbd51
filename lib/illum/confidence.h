#pragma once
// Confidence of the learned field, for a "scan here next" image beside the live feedback.
//
// Per model c, from what it has learned:
//   count term  n_c / (n_c + samples_half)                       (n_c: samples that updated it)
//   error term  h / (h + r_c),  r_c = sqrt(E_c / 3 * P_c,00) / (mean |beta_c,0| + floor)
// r_c is the relative standard error of its intercept: the residual level E_c (BandwidthTraces:
// the decayed mean of squared a-priori errors, summed over the channels) times the intercept's
// variance factor P_00 (p_initial for a model no sample has excited, about 1 / sum of weights
// once it has learned). It is what more scanning reduces: a noisy camera's residual stays, its
// standard error falls, so a region scanned enough stops asking for more.
// At a point, the models' terms are blended as Eq. 4 blends their predictions, and scaled by
// min(1, sum of weights / full_weight): 0 where no model answers (unseen), low at the fringe of
// what was seen.

#include <cstddef>

#include <Eigen/Core>

#include "lib/illum/illumination_field.h"
#include "lib/illum/local_model.h"

namespace relume::illum {

struct ConfidenceParams {
  double samples_half = 16;
  double relative_error_half = 0.1;
  double radiance_floor = 0.01;  // linear radiance: keeps the ratio finite on black surfaces
  // The sum of weights at which a point counts as fully covered. Models are created where no
  // other weighs eps (0.1), so inside a scanned surface the sum dips to a few eps between their
  // centres: at 1, those gaps drew the model lattice into the image (room_a).
  double full_weight = 0.3;
};

// In [0, 1]; 0 for a model whose state is not finite.
double ModelConfidence(const LocalModel& m, const ConfidenceParams& params = {});

// out[i] in [0, 1]; NaN where x[i] or n[i] is not finite. Parallel; order-independent.
void ConfidenceBatch(const IlluminationField& field, const Eigen::Vector3f* x,
                     const Eigen::Vector3f* n, size_t count, float* out,
                     const ConfidenceParams& params = {});

// Eq. 4's estimate and the confidence together, in one pass over each point's models (what the
// live feedback needs): L[i] NaN and conf[i] 0 where no model answers; both NaN where x[i] or
// n[i] is not finite.
void EstimateAndConfidenceBatch(const IlluminationField& field, const Eigen::Vector3f* x,
                                const Eigen::Vector3f* n, size_t count, Eigen::Vector3f* L,
                                float* conf, const ConfidenceParams& params = {});

}  // namespace relume::illum
