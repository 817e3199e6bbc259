// Helpers shared by the replay subcommands (`odometry`, `localize`, `map`): inputs beside a log,
// the detector built from its three files, control-point error tables and series, output dirs.
#pragma once

#include <memory>
#include <string>
#include <vector>

#include "signloc/detector/detector.hpp"
#include "signloc/platform/run_files.hpp"
#include "signloc/profiling.hpp"
#include "signloc/sim/replay.hpp"

namespace signloc::tool {

/// `name` in the directory of `log` (e.g. control_points.csv, groundtruth.tum).
std::string besideLog(const std::string& log, const char* name);
/// `path` if given, else `name` beside the log.
std::string orBesideLog(const std::string& path, const std::string& log, const char* name);

/// A configured detector from calib.yaml, the sign spec and the perceptron weights; nullptr and
/// *error (naming the file) on failure.
std::unique_ptr<Detector> makeDetector(const std::string& calib_path, const std::string& spec_path,
                                       const std::string& weights_path, PerfRegistry* perf,
                                       std::string* error);

/// Creates `dir` (and parents); "" or a sentence naming it.
std::string makeOutputDir(const std::string& dir);

/// One column of a control-point error table.
struct ErrorColumn {
  std::string name;  ///< CSV header and table heading, e.g. "error_filter_m"
  std::vector<double> error_m;
};

/// Writes "name,t,<columns...>" (one row per point); "" or a sentence naming the file.
std::string writeControlPointErrors(const std::string& path,
                                    const std::vector<platform::ControlPointRecord>& points,
                                    const std::vector<ErrorColumn>& columns);
/// Prints the same as an aligned table on stdout (two-space indent).
void printControlPointErrors(const std::vector<platform::ControlPointRecord>& points,
                             const std::vector<ErrorColumn>& columns);
/// A Fig. 8 series: the errors at the points' times.
sim::ErrorSeries errorSeries(const std::string& label, const std::string& colour,
                             const std::vector<platform::ControlPointRecord>& points,
                             const std::vector<double>& error_m);

}  // namespace signloc::tool
