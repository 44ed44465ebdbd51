#pragma once
// `relume evaluate --dataset DIR --out DIR [key=value ...]`: learns a reference sequence in
// lockstep, scores the Eq. 4 estimate and the AR composites at its eval views, against the
// baselines, and writes report.json, report.html and its plots.

#include <string>
#include <vector>

namespace relume::cli {

// Returns the process exit code: 0 ok, 1 failed while running, 2 bad input (a missing file is
// named).
int Evaluate(const std::string& dataset, const std::string& out,
             const std::vector<std::string>& overrides);

}  // namespace relume::cli
