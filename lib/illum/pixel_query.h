#pragma once
// PixelQuery: Eq. 4's estimate and the confidence (confidence.h) at one frame's pixels, what the
// live feedback shows, as EstimateAndConfidenceBatch gives them point by point but in a fraction
// of the time. Point by point, each pixel looks its cell up, tests each of its ~17 candidates
// and weighs the ~3 that answer from their scattered records, in double. Here the points are
// taken in square tiles of the image, whose points lie close together on the surface: a tile
// gathers its cells' candidates once, keeps those whose support reaches the tile's bounding box,
// and weighs each against the groups of eight of the tile's points whose boxes it reaches, eight
// points at a time, in float. A model's record and its confidence are read once a tile instead of
// once a pixel. room_a: 8.5 ms a 640x480 frame against 24.9 (bench/feedback_bench). RunGroups
// takes points that lie in no image (the emitter fit's ray hits) in groups given by their order.
//
// The answers are Eq. 4's, in float arithmetic: coordinates are taken relative to a point of the
// tile, so rounding is relative to the tile's size, not the room's. They differ from the double
// path by float rounding (about 1e-6 relative), except at a point within that rounding of a
// gate or of query_eps, where a model may be counted on one side and not the other
// (tests/illum/pixel_query_test.cpp).

#include <cstddef>
#include <cstdint>
#include <memory>
#include <vector>

#include <Eigen/Core>

#include "lib/illum/confidence.h"
#include "lib/illum/illumination_field.h"

namespace relume::illum {

struct PixelQueryParams {
  // Tiles are this many points' mean spacings on a side: 8 makes a tile of 64 points, eight
  // groups of eight, on room_a about five cells of the model grid. Chosen with
  // bench/feedback_bench (bench/README.md).
  int tile_points = 8;
  ConfidenceParams confidence;
};

// Where PixelQuery::RunToImages writes: at each point's pixel, L times gain_rgb into
// estimate_bgr (three floats a pixel, B G R) and the confidence into confidence (one), except at
// a point whose flags meet reject_mask, whose pixel is left as it was.
struct PixelImages {
  float* estimate_bgr = nullptr;
  float* confidence = nullptr;
  const uint8_t* flags = nullptr;  // per point; null: none rejected
  uint8_t reject_mask = 0;
  Eigen::Vector3f gain_rgb = Eigen::Vector3f::Ones();
};

class PixelQuery {
 public:
  explicit PixelQuery(PixelQueryParams params = {});
  ~PixelQuery();
  PixelQuery(const PixelQuery&) = delete;
  PixelQuery& operator=(const PixelQuery&) = delete;

  // For points i in [0, count) seen at pixel pixel_index[i] (y * image_width + x) of an image
  // image_width x image_height: L[i] and conf[i] as EstimateAndConfidenceBatch gives them (L NaN
  // and conf 0 where no model answers; both NaN where x[i] or n[i] is not finite). A
  // pixel_index outside the image is refused (std::invalid_argument). Parallel; the answers do
  // not depend on the threads. Keeps its scratch for the next frame: one Run at a time.
  void Run(const IlluminationField& field, const Eigen::Vector3f* x, const Eigen::Vector3f* n,
           const uint32_t* pixel_index, size_t count, int image_width, int image_height,
           Eigen::Vector3f* L, float* conf);
  // Run's answers written straight into images (PixelImages), as the live feedback shows them:
  // the same values, without a second pass over the points to place them.
  void RunToImages(const IlluminationField& field, const Eigen::Vector3f* x,
                   const Eigen::Vector3f* n, const uint32_t* pixel_index, size_t count,
                   int image_width, int image_height, const PixelImages& out);

  // The same answers at points that lie in no image, in groups of tile_points^2 consecutive
  // entries of order (each < points): L[i] and, where conf is not null, conf[i] for every i in
  // order. Fast where consecutive entries lie close together (points sorted by grid cell);
  // the grouping decides only the float rounding, never which models answer. An entry of
  // order >= points is refused (std::invalid_argument). Parallel.
  void RunGroups(const IlluminationField& field, const Eigen::Vector3f* x, const Eigen::Vector3f* n,
                 size_t points, const uint32_t* order, size_t count, Eigen::Vector3f* L,
                 float* conf);

  // RunGroups with, at each point i, the model exclude[i] left out (an id that is no model's
  // leaves none out): L[i] is Eq. 4 over the others (NaN where none answers), weight[i] the sum
  // of their weights (0 there; NaN with L where x[i] or n[i] is not finite). What removing that
  // model would leave (model_pruning.h).
  void RunGroupsExcluding(const IlluminationField& field, const Eigen::Vector3f* x,
                          const Eigen::Vector3f* n, const uint32_t* exclude, size_t points,
                          const uint32_t* order, size_t count, Eigen::Vector3f* L, float* weight);

  // The tiles of the last Run and the candidates their boxes kept, summed over tiles, for the
  // bench.
  size_t tiles() const { return tiles_; }
  size_t models_weighed() const { return models_weighed_; }

 private:
  void Tiles(const IlluminationField& field, const Eigen::Vector3f* x, const Eigen::Vector3f* n,
             const uint32_t* pixel_index, size_t count, int image_width, int image_height,
             Eigen::Vector3f* L, float* conf, const PixelImages* images);
  void Groups(const IlluminationField& field, const Eigen::Vector3f* x, const Eigen::Vector3f* n,
              const uint32_t* exclude, size_t points, const uint32_t* order, size_t count,
              Eigen::Vector3f* L, float* conf, float* weight);
  struct Scratch;
  PixelQueryParams params_;
  std::vector<uint32_t> tile_of_, tile_start_, order_;
  std::unique_ptr<Scratch> scratch_;
  size_t tiles_ = 0, models_weighed_ = 0;
};

}  // namespace relume::illum
