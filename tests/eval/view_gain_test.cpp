// The gain a held-out view is predicted at, against closed forms: linear in time between the
// learned frames around the view's stamp, the nearest beyond the ends, and the mean without one;
// and the views' stamps as views.json gives them.
#include "lib/eval/view_gain.h"

#include <filesystem>
#include <fstream>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "lib/eval/eval_views.h"

namespace relume::eval {
namespace {

// A view pose that no frame can be compared with: the mean stands for it.
const Eigen::Isometry3d kNoPose(Eigen::Matrix4d::Constant(NAN));

std::vector<LearnedFrameGain> ThreeFrames() {
  return {{1'000'000'000, {1.0, 1.0, 1.0}},
          {2'000'000'000, {2.0, 1.5, 1.0}},
          {4'000'000'000, {4.0, 1.5, 0.5}}};
}

TEST(ViewGain, IsLinearInTimeBetweenTheLearnedFramesAroundTheViewsStamp) {
  const ViewGain g = PredictViewGain(ThreeFrames(), 3'000'000'000, kNoPose);
  EXPECT_EQ(g.source, ViewGainSource::kStamp);
  EXPECT_NEAR(g.gain_rgb.x(), 3.0, 1e-12);
  EXPECT_NEAR(g.gain_rgb.y(), 1.5, 1e-12);
  EXPECT_NEAR(g.gain_rgb.z(), 0.75, 1e-12);
  const ViewGain quarter = PredictViewGain(ThreeFrames(), 1'250'000'000, kNoPose);
  EXPECT_NEAR(quarter.gain_rgb.x(), 1.25, 1e-12);
  EXPECT_NEAR(PredictViewGain(ThreeFrames(), 2'000'000'000, kNoPose).gain_rgb.x(), 2.0, 1e-12);
}

TEST(ViewGain, TakesTheNearestFrameBeyondEitherEnd) {
  EXPECT_EQ(PredictViewGain(ThreeFrames(), 0, kNoPose).gain_rgb, Eigen::Vector3d(1, 1, 1));
  EXPECT_EQ(PredictViewGain(ThreeFrames(), 9'000'000'000, kNoPose).gain_rgb,
            Eigen::Vector3d(4, 1.5, 0.5));
}

TEST(ViewGain, DoesNotDependOnTheOrderTheFramesWereLearnedIn) {
  std::vector<LearnedFrameGain> shuffled = ThreeFrames();
  std::swap(shuffled[0], shuffled[2]);
  for (const int64_t t : {0LL, 1'250'000'000LL, 3'000'000'000LL, 9'000'000'000LL}) {
    EXPECT_EQ(PredictViewGain(shuffled, t, kNoPose).gain_rgb,
              PredictViewGain(ThreeFrames(), t, kNoPose).gain_rgb)
        << "at " << t << " ns";
  }
}

TEST(ViewGain, IsTheMeanOfTheLearnedFramesWithoutAStamp) {
  const ViewGain g = PredictViewGain(ThreeFrames(), std::nullopt, kNoPose);
  EXPECT_EQ(g.source, ViewGainSource::kMean);
  EXPECT_NEAR(g.gain_rgb.x(), 7.0 / 3, 1e-12);
  EXPECT_NEAR(g.gain_rgb.y(), 4.0 / 3, 1e-12);
  EXPECT_NEAR(g.gain_rgb.z(), 2.5 / 3, 1e-12);
}

TEST(ViewGain, SkipsGainsThatAreNotFiniteAndPositiveAndIsOneWithoutFrames) {
  std::vector<LearnedFrameGain> frames = ThreeFrames();
  frames.insert(frames.begin() + 1, {1'500'000'000, {NAN, 1.0, 1.0}});
  frames.push_back({5'000'000'000, {0.0, 1.0, 1.0}});
  EXPECT_NEAR(PredictViewGain(frames, 1'500'000'000, kNoPose).gain_rgb.x(), 1.5, 1e-12);
  EXPECT_NEAR(PredictViewGain(frames, std::nullopt, kNoPose).gain_rgb.x(), 7.0 / 3, 1e-12);
  const ViewGain none = PredictViewGain({}, 0, kNoPose);
  EXPECT_EQ(none.source, ViewGainSource::kNone);
  EXPECT_EQ(none.gain_rgb, Eigen::Vector3d::Ones());
}

// Frames along x looking along +z, 2 m from what they see, each with its own gain; the sixth is at
// the view's place but turned a quarter turn away from what it sees.
std::vector<LearnedFrameGain> FramesAlongX() {
  std::vector<LearnedFrameGain> frames;
  for (int i = 0; i < 5; ++i) {
    LearnedFrameGain f;
    f.stamp_ns = i;
    f.gain_rgb = Eigen::Vector3d::Constant(1.0 + i);
    f.world_from_camera.translation() = Eigen::Vector3d(i, 0, 0);
    f.mean_depth_m = 2;
    frames.push_back(f);
  }
  LearnedFrameGain turned = frames[2];
  turned.gain_rgb = Eigen::Vector3d::Constant(100);
  turned.world_from_camera.translation().x() = 2.2;
  turned.world_from_camera.linear() =
      Eigen::AngleAxisd(M_PI / 2, Eigen::Vector3d::UnitY()).matrix();
  frames.push_back(turned);
  return frames;
}

TEST(ViewGain, WithoutAStampIsTheGainOfTheFramesThatSawWhatTheViewSees) {
  Eigen::Isometry3d view = Eigen::Isometry3d::Identity();
  view.translation() = Eigen::Vector3d(2.2, 0, 0);
  const ViewGain g = PredictViewGain(FramesAlongX(), std::nullopt, view);
  EXPECT_EQ(g.source, ViewGainSource::kNearestViews);
  // The four nearest by content: frames 2, 3, 1 and 4, at 0.1, 0.4, 0.6 and 0.9 (the turned one
  // is pi / 2 away), weighted 1 / (d + 0.02).
  const double d[4] = {0.1, 0.4, 0.6, 0.9}, gain[4] = {3, 4, 2, 5};
  double sum = 0, weights = 0;
  for (int j = 0; j < 4; ++j) {
    sum += gain[j] / (d[j] + 0.02);
    weights += 1 / (d[j] + 0.02);
  }
  EXPECT_NEAR(g.gain_rgb.x(), sum / weights, 1e-9);
  // A frame with no depth cannot be compared: it is left out, and with none left, the mean.
  std::vector<LearnedFrameGain> flat = FramesAlongX();
  for (auto& f : flat) f.mean_depth_m = 0;
  const ViewGain mean = PredictViewGain(flat, std::nullopt, view);
  EXPECT_EQ(mean.source, ViewGainSource::kMean);
  EXPECT_NEAR(mean.gain_rgb.x(), (15.0 + 100) / 6, 1e-9);
}

// A views.json of one view with the given extra field; the dataset's folder.
std::filesystem::path OneView(const std::string& name, const nlohmann::json& extra) {
  const auto dir = std::filesystem::temp_directory_path() / ("relume_view_stamp_" + name);
  std::filesystem::remove_all(dir);
  std::filesystem::create_directories(dir / "eval");
  nlohmann::json v = {{"name", "view0"},
                      {"pose", {{1, 0, 0, 0}, {0, 1, 0, 0}, {0, 0, 1, 0}, {0, 0, 0, 1}}}};
  if (!extra.is_null()) v.update(extra);
  std::ofstream(dir / "eval" / "views.json") << nlohmann::json::array({v}).dump();
  return dir;
}

TEST(EvalViews, ReadsAViewsStampInSecondsAndNamesTheViewOfABadOne) {
  core::CameraCalibration c;
  c.intrinsics = {8, 6, 10, 10, 3.5, 2.5, {}};
  EXPECT_FALSE(LoadEvalViews(OneView("none", {}).string(), {}, c)[0].stamp_ns.has_value());
  const auto stamped = LoadEvalViews(OneView("ok", {{"stamp", 12.25}}).string(), {}, c);
  ASSERT_TRUE(stamped[0].stamp_ns.has_value());
  EXPECT_EQ(*stamped[0].stamp_ns, 12'250'000'000);
  for (const auto& [name, bad] :
       {std::pair<std::string, nlohmann::json>{"text", "noon"}, {"huge", 1e300}}) {
    const auto dir = OneView(name, {{"stamp", bad}});
    try {
      LoadEvalViews(dir.string(), {}, c);
      ADD_FAILURE() << "a stamp of " << bad.dump() << " was read";
    } catch (const EvalDataError& e) {
      const std::string what = e.what();
      EXPECT_NE(what.find("views.json: view 0"), std::string::npos) << what;
      EXPECT_NE(what.find("stamp"), std::string::npos) << what;
    }
  }
}

}  // namespace
}  // namespace relume::eval
