#pragma once
// ReportSection: one scoring node's contribution to an evaluation report, published once, at the
// end of the stream. The body's schema is lib/eval/report.h's (eval::ToSection).

#include <nlohmann/json.hpp>

#include "msgs/header.h"

namespace relume::msgs {

struct ReportSection {
  static constexpr const char* kTypeName = "ReportSection";
  Header header;  // stamp of the last message the section covers
  nlohmann::json body;
};

}  // namespace relume::msgs
