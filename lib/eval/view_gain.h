#pragma once
// The exposure a held-out view is predicted at. A camera under auto exposure or drifting white
// balance records each frame at its own gain, a held-out frame included, and a prediction of
// that frame must not take its gain from the frame's own pixels (that is the gain-aligned PSNR's
// part). The learned frames tell what the camera's gain was, in the field's units: the gain each
// was divided by before it was learned, times its reported exposure over the reference one. At
// a view's stamp the prediction is the gain of the learned frames around it, linear in time (the
// nearest beyond either end). A view without a stamp gets the gain of the learned frames that saw
// what it sees: an auto exposure meters the view, so frames of like content had like gains. They
// are the k nearest by the share of content two views do not share, about
//   d = angle between their optical axes + |c_1 - c_2| / (the learned frame's mean depth)
// (a turn by the field of view, about a radian, or a shift by the depth, sees another scene),
// weighted by 1 / (d + d_0). Without poses, the mean of all learned frames: their mean minimises
// the expected squared error for a view taken at an unknown time of the log. A field's scale is
// otherwise the first frames' exposure, which is as arbitrary on a real log as any single
// frame's. On the sim camera's every-effect sequence (README), whose gains range from 0.9 to 3,
// the estimate read 28.2 dB at the gains of the nearest views (the same from the views' stamps),
// 24.2 at the mean gain and 17.6 at the first frame's; the best voxel volume, whose raw averages
// hold the gains of the frames that saw each voxel, read 25.1.

#include <cstdint>
#include <optional>
#include <vector>

#include <Eigen/Geometry>

namespace relume::eval {

struct LearnedFrameGain {
  int64_t stamp_ns = 0;
  Eigen::Vector3d gain_rgb = Eigen::Vector3d::Ones();  // camera units / field units
  Eigen::Isometry3d world_from_camera = Eigen::Isometry3d::Identity();
  double mean_depth_m = 0;  // of its samples; 0: the frame has no pose to compare
};

struct ViewGainParams {
  int nearest = 4;               // learned frames a view without a stamp is predicted from
  double distance_floor = 0.02;  // d_0: a frame at the view's own pose does not take all weight
};

enum class ViewGainSource { kNone, kStamp, kNearestViews, kMean };

struct ViewGain {
  Eigen::Vector3d gain_rgb = Eigen::Vector3d::Ones();  // what the estimate is multiplied by
  ViewGainSource source = ViewGainSource::kNone;       // kNone: no frame was learned
};

// `frames` in any order. Frames whose gain is not finite and positive are skipped.
ViewGain PredictViewGain(const std::vector<LearnedFrameGain>& frames,
                         std::optional<int64_t> view_stamp_ns,
                         const Eigen::Isometry3d& view_world_from_camera,
                         const ViewGainParams& p = {});

const char* ToString(ViewGainSource s);

}  // namespace relume::eval
