#pragma once
// What removing a model would cost the field, for pruning under a memory budget (RFWR prunes a
// model whose neighbours predict its samples as well as it does; method.md section 2).
//
// A model's removal changes Eq. 4 only inside its support. RemovalCosts evaluates the field with
// and without it at five points of its support (the centre and +-b along each tangent axis):
//   cost_c = b_c^2 * mean over the points of |L_with - L_without|^2    (summed over channels)
// where L_without is 0 at a point no other model answers (a hole costs its whole radiance, so
// bright surfaces keep their models before dark ones), and b_c^2 is the area the model speaks
// for. A model is redundant when its removal leaves no hole and changes the field by less than
// its own residual level (mean |L_with - L_without|^2 <= E_c / 3 per channel): its neighbours
// predict its samples as well as it does. Others may still be removed when the budget demands,
// cheapest first.

#include <cstdint>
#include <vector>

#include "lib/illum/illumination_field.h"
#include "lib/illum/local_model.h"
#include "lib/illum/model_grid.h"
#include "lib/illum/model_store.h"
#include "lib/illum/reach_key.h"

namespace relume::illum {

struct RemovalCost {
  double cost = 0;  // see above; finite and >= 0
  bool redundant = false;
};

// One per model of the field, in id order: the field asked at its models' points in groups
// that share their candidates (PixelQuery::RunGroupsExcluding, in float), each model's own term
// in double. The points are rounded to float world coordinates, as the samples the models were
// learned from are (0.5 mm at 1e4 m from the origin). Parallel; the result does not depend on
// threads.
std::vector<RemovalCost> RemovalCosts(const IlluminationField& field);

// Picks models to remove, cheapest first, until `count` are picked or none is left. Of two
// models listed at one's centre where either weighs more than query_eps at the other's centre,
// only one is picked in a call, so that two neighbours that each make the other redundant are
// not both removed (call again, with costs recomputed, for more).
std::vector<uint32_t> PickRemovals(const ModelStore& store, const ModelGrid& grid,
                                   const WeightGate& gate, double query_eps,
                                   const std::vector<RemovalCost>& costs, size_t count);

// Each picked model is absorbed by its neighbour that weighs most at its centre (not itself
// picked): that neighbour's bandwidth grows, up to b_cap, until its support reaches as far as
// the removed model's did, so that removing a model in smooth light leaves no hole for new
// samples to fill with a new model again. Returns the absorbers with their grown bandwidths, in
// id order (each once, only those that grow). *absorbed (if given) counts the removals that found
// a neighbour.
struct Absorption {
  uint32_t id;
  float b;
};
std::vector<Absorption> Absorptions(const ModelStore& store, const ModelGrid& grid,
                                    const WeightGate& gate, double query_eps, double b_cap,
                                    const std::vector<uint32_t>& picked,
                                    size_t* absorbed = nullptr);

}  // namespace relume::illum
