#pragma once
// `relume run LAUNCH [key=value ...]`: builds the graph of a launch file and runs it to its end,
// printing per-node statistics and writing them as JSON to stats_path ('' = nowhere).

#include <string>
#include <vector>

namespace relume::cli {

// Exit codes: 0 ok; 1 a node failed (its name and message are printed); 2 a bad launch file or
// argument; 130 aborted by a second interrupt.
int RunLaunch(const std::string& launch_path, const std::vector<std::string>& overrides,
              const std::string& stats_path, double deadlock_timeout_s, bool quiet);
// The same for a launch file built into the binary: `name` stands in for its file name.
int RunLaunchText(const std::string& text, const std::string& name,
                  const std::vector<std::string>& overrides, const std::string& stats_path,
                  double deadlock_timeout_s, bool quiet);

}  // namespace relume::cli
