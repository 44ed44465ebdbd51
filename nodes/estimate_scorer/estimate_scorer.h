#pragma once
// estimate_scorer: scores an estimator's fields against a reference sequence's held-out views
// (lib/eval/scoring.h): each field the estimator publishes is one point of the error-against-
// learning-time curve, and the last is the final score. At the end it publishes its section of
// the report. Fields are let go as soon as they are scored, so that the learner never copies on
// their account. Each view's estimate is predicted at the camera's gain when the view was taken
// (lib/eval/view_gain.h: from the learned frames' gains in the stats, at the view's stamp, or
// their mean), as the held-out frame of a camera under auto exposure was recorded.
//
//   inputs:
//     stats : LearningStats  per frame: what learning it cost, and the memory it holds
//     snapshot : IlluminationSnapshot  the fields to score (null ones are skipped)
//   outputs:
//     section : ReportSection  an "estimate" section (lib/eval/report.h), at the end
//   parameters:
//     dataset : string (required)  the sequence folder: eval/views.json and its ground truth
//     name : string (required)  the estimator's name in the report
//     role : string = "main"  'main' (the method) or 'baseline'
//     mesh : string = ""  the room mesh; "" = <dataset>/mesh/scene.ply
//     calibration : string = ""  calibration file; "" = <dataset>/calib/camera.yaml
//     images : string = ""  folder for each view's estimate, truth and error images ('' = none)
//     series : string = ""  the learner family of an accuracy-against-memory curve ('' = none)
//     memory_budget_mb : double = 0 [MB]  the budget its learner ran under, for that curve

#include <memory>
#include <string>
#include <vector>

#include "lib/eval/eval_views.h"
#include "lib/eval/report.h"
#include "lib/eval/view_gain.h"
#include "lib/geometry/embree_scene.h"
#include "lib/geometry/pixel_rays.h"
#include "lib/graph/node.h"
#include "lib/io/color_linearizer.h"
#include "msgs/illumination_snapshot.h"
#include "msgs/learning_stats.h"
#include "msgs/report_section.h"

namespace relume::nodes {

struct EstimateScorerNodeParams {
  std::string dataset, name, role = "main", mesh, calibration, images;
  std::string series;
  double memory_budget_mb = 0;
};

class EstimateScorerNode : public graph::Node {
 public:
  explicit EstimateScorerNode(const graph::NodeConfig& config);
  void Start() override;
  void OnEndOfStream() override;

 private:
  void OnStats(const msgs::LearningStats& s);
  void Score(const core::RadianceField& field);
  void WriteImages() const;

  EstimateScorerNodeParams params_;
  graph::OutputPort<msgs::ReportSection>& section_out_;
  std::shared_ptr<geometry::EmbreeScene> room_;
  std::unique_ptr<geometry::PixelRayTable> rays_;
  std::unique_ptr<io::ColorLinearizer> linearizer_;
  std::vector<eval::EvalView> views_;
  eval::EstimateRun run_;
  std::vector<eval::LearnedFrameGain> frame_gains_;  // of the learned frames, in stamp order
  double cumulative_ms_ = 0;
  size_t models_ = 0, bytes_ = 0;
  msgs::Header last_;
  bool scored_any_ = false;
  uint64_t scored_version_ = 0;
  std::vector<cv::Mat> last_estimates_;  // per view, of the last field (with images only)
};

}  // namespace relume::nodes
