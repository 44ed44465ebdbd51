#include "nodes/eval_report/eval_report.h"

#include <iostream>

#include "lib/eval/report.h"
#include "lib/graph/node_registry.h"

namespace relume::nodes {

EvalReportNode::EvalReportNode(const graph::NodeConfig& config) : Node(config) {
  auto& p = params_;
  p.out = DeclareRequiredParam<std::string>("out", "", "the report's folder");
  p.dataset = DeclareParam("dataset", p.dataset, "", "the sequence, as the report names it");
  p.tracker =
      DeclareParam("tracker", p.tracker, "", "where the poses came from, as the report names it");
  p.pixel_stride = DeclareParam("pixel_stride", p.pixel_stride, "px",
                                "the ray-caster's, as the report states it");
  p.ar_left_out = DeclareParam("ar_left_out", p.ar_left_out, "",
                               "why the report has no AR part ('' = it has one, or none was "
                               "asked for)");
  p.rig = DeclareParam("rig", p.rig, "",
                       "where the colour camera was placed on the rig, as the report states it "
                       "('' = the calibration's, unfitted)");
  DeclareInput<msgs::ReportSection>(
      "section", [this](const auto& s) { sections_.push_back(s->body); }, "every scorer's section",
      graph::QueuePolicy::Blocking(64));
}

void EvalReportNode::OnEndOfStream() {
  nlohmann::json info = {{"dataset", params_.dataset},
                         {"tracker", params_.tracker},
                         {"pixel_stride", params_.pixel_stride}};
  if (!params_.ar_left_out.empty()) info["ar_left_out"] = params_.ar_left_out;
  if (!params_.rig.empty()) info["rig"] = params_.rig;
  nlohmann::json report;
  try {
    report = eval::AssembleReport(sections_, info);
  } catch (const std::invalid_argument& e) {
    throw std::runtime_error(std::string("cannot assemble the report: ") + e.what());
  }
  eval::WriteReport(report, params_.out);
  std::cerr << "relume: " << Context() << ": " << sections_.size() << " sections, report in "
            << params_.out << "/report.json\n";
}

}  // namespace relume::nodes

RELUME_REGISTER_NODE(relume::nodes::EvalReportNode, "eval_report",
                     "Writes the evaluation report from the scorers' sections")
