#pragma once
// FeedbackImage: the live feedback's two images of one frame, Eq. 4's estimate and the confidence
// (confidence.h) at each pixel's surface sample, from PixelQuery.
//
// With stride k > 1 the field is asked at every k-th pixel of every k-th row (the anchors), and a
// pixel between them takes the bilinear blend of the anchors around it where each of those has
// an answer and the pixel and they lie on one surface: the top left anchor is tested against the
// others, and the pixel against it, each pair having normals within same_surface_deg and lying
// within a pixel footprint of one another's tangent plane, at most 4k footprints apart. Every
// other pixel is asked for itself. So no depth step, crease or hole is blurred across, nor
// an unanswered region bled into, except that a pixel between anchors that answer may itself lie
// just beyond every model (the ragged edge of what was learned) and is then blended. Only the
// field's variation within a surface between anchors is smoothed: on room_a at 640x480
// (bench/feedback_bench) the blended images read 45.9 dB against Eq. 4 at every pixel at stride
// 2 (38.9 dB when each anchor stood for its block), 38.2 dB at stride 4 (32.5). The confidence
// is blended likewise; its sum-of-weights factor varies at the models' spacing, so it follows
// Eq. 4's less closely.

#include <cstddef>
#include <cstdint>
#include <vector>

#include <Eigen/Core>

#include "lib/core/surface_sample_set.h"
#include "lib/illum/illumination_field.h"
#include "lib/illum/pixel_query.h"

namespace relume::illum {

struct FeedbackImageParams {
  // 1: every pixel asked for itself, the image Eq. 4 gives.
  int stride = 1;
  double same_surface_deg = 10;
  PixelQueryParams query;
};

// Throws core::ParamError naming the first unusable parameter.
void Validate(const FeedbackImageParams& p);

class FeedbackImage {
 public:
  explicit FeedbackImage(FeedbackImageParams params = {});

  // Writes both images of the frame `set` (set.image_width x set.image_height, row-major):
  // estimate_bgr gets three floats a pixel (linear B, G, R), confidence one. A pixel with an
  // unrejected sample gets Eq. 4's estimate times gain_rgb (NaN where no model answers) and the
  // confidence (0 there); every other pixel NaN in both. gain_rgb takes the field's radiance to
  // the frame's camera units (its fitted gain times its exposure over the reference one), so
  // that the estimate can be set beside the frame under auto exposure; it must be finite and
  // positive (std::invalid_argument). Samples are one per pixel, as a ray-caster gives
  // them; a pixel index outside the image is refused (std::invalid_argument). Parallel; the
  // images do not depend on the threads. Keeps its buffers for the next frame: one Make at a
  // time.
  void Make(const IlluminationField& field, const core::SurfaceSampleSet& set, float* estimate_bgr,
            float* confidence, const Eigen::Vector3f& gain_rgb = Eigen::Vector3f::Ones());

  const FeedbackImageParams& params() const { return params_; }
  // Of the last Make's unrejected samples: how many were asked of the field, how many blended.
  size_t queried() const { return queried_; }
  size_t blended() const { return blended_; }

 private:
  // Asks the field at points_'s gathered samples and writes their pixels.
  void QueryGathered(const IlluminationField& field, const core::SurfaceSampleSet& set,
                     const Eigen::Vector3f& gain_bgr, float* estimate_bgr, float* confidence);
  void Blend(const core::SurfaceSampleSet& set, const Eigen::Vector3f& gain_bgr,
             float* estimate_bgr, float* confidence);

  FeedbackImageParams params_;
  float cos_same_;
  PixelQuery query_;
  std::vector<int32_t> anchor_at_;  // per anchor pixel: its entry of the anchors' answers, or -1
  // The points asked of the field (anchors, then the pixels no blend may stand for), and their
  // answers.
  std::vector<uint32_t> points_;
  std::vector<Eigen::Vector3f> x_, n_, L_;
  std::vector<uint32_t> pixel_;
  std::vector<float> conf_;
  // The anchors' answers, kept while the others are blended from them.
  std::vector<Eigen::Vector3f> anchor_L_;
  std::vector<float> anchor_conf_;
  std::vector<std::vector<uint32_t>> unblended_;  // per block of samples, in order
  struct Cell {
    int anchor;  // the anchor column (row) at or before it
    float frac;  // its share of the next
  };
  std::vector<Cell> column_, row_;
  std::vector<uint8_t> cell_blends_;  // per cell of four anchors: which blends it allows
  size_t queried_ = 0, blended_ = 0;
};

}  // namespace relume::illum
