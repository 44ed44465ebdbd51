#pragma once
// eval_report: gathers the scoring nodes' sections and, at the end, writes the evaluation report
// (lib/eval/report.h): report.json, its plots and report.html.
//
//   inputs:
//     section : ReportSection  every scorer's section; any number of publishers
//   parameters:
//     out : string (required)  the report's folder
//     dataset : string = ""  the sequence, as the report names it
//     tracker : string = "groundtruth"  where the poses came from, as the report names it
//     pixel_stride : int = 1 [px]  the ray-caster's, as the report states it
//     ar_left_out : string = ""  why the report has no AR part ('' = it has one, or none was
//                                asked for)
//     rig : string = ""  where the colour camera was placed on the rig, as the report states it
//                        ('' = the calibration's, unfitted)

#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "lib/graph/node.h"
#include "msgs/report_section.h"

namespace relume::nodes {

struct EvalReportNodeParams {
  std::string out, dataset, tracker = "groundtruth", ar_left_out, rig;
  int pixel_stride = 1;
};

class EvalReportNode : public graph::Node {
 public:
  explicit EvalReportNode(const graph::NodeConfig& config);
  void OnEndOfStream() override;

 private:
  EvalReportNodeParams params_;
  std::vector<nlohmann::json> sections_;
};

}  // namespace relume::nodes
