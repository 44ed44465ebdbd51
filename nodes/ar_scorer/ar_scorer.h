#pragma once
// ar_scorer: scores AR frames of a reference sequence's held-out views (from eval_views, through
// an ar_renderer) against its AR references (lib/eval/scoring.h: PSNR over all pixels and over
// the pixels that inserting the objects changes), or, with source 'frame', the backgrounds
// themselves: the "background alone" baseline. At the end it publishes its section of the report.
// A message's sequence number is its view's index in views.json.
//
//   inputs (source 'image'):
//     image : ImageMsg  the AR frames
//     stats : ArFrameStats  what each cost, and the HDR fit
//   inputs (source 'frame'):
//     frame : RgbdFrame  the views' backgrounds
//   outputs:
//     section : ReportSection  an "ar" section (lib/eval/report.h), at the end
//   parameters:
//     dataset : string (required)  the sequence folder: eval/views.json and its AR references
//     name : string (required)  the renderer's name in the report
//     role : string = "main"  'main', 'baseline' or 'sweep' (a point of error against time)
//     source : string = "image"  'image' (ImageMsg + ArFrameStats) or 'frame' (RgbdFrame)
//     calibration : string = ""  calibration file; "" = <dataset>/calib/camera.yaml
//     write : string = ""  where to save each frame; {view} is the view's name ('' = nowhere)
//     write_reference : string = ""  where to save each view's reference, the same way
//     note : string = ""  a remark for the report, e.g. where an environment map was captured

#include <map>
#include <memory>
#include <string>
#include <vector>

#include "lib/eval/eval_views.h"
#include "lib/eval/report.h"
#include "lib/graph/node.h"
#include "msgs/ar_frame_stats.h"
#include "msgs/image_msg.h"
#include "msgs/report_section.h"
#include "msgs/rgbd_frame.h"

namespace relume::nodes {

struct ArScorerNodeParams {
  std::string dataset, name, role = "main", source = "image", calibration, write, write_reference,
                             note;
};

class ArScorerNode : public graph::Node {
 public:
  explicit ArScorerNode(const graph::NodeConfig& config);
  void Start() override;
  void OnEndOfStream() override;

 private:
  void Score(const msgs::Header& header, const cv::Mat& bgr8);
  void OnStats(const msgs::ArFrameStats& s);
  const eval::EvalView& ViewOf(const msgs::Header& header) const;

  ArScorerNodeParams params_;
  graph::OutputPort<msgs::ReportSection>& section_out_;
  std::vector<eval::EvalView> views_;
  std::map<uint64_t, eval::ArViewResult> results_;  // by view index
  eval::ArRun run_;
  msgs::Header last_;
  bool seen_stats_ = false;
};

}  // namespace relume::nodes
