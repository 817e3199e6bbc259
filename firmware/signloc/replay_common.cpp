#include "replay_common.hpp"

#include <cstdio>
#include <filesystem>

#include "signloc/platform/detector_calibration.hpp"
#include "signloc/platform/perceptron_file.hpp"
#include "signloc/platform/sign_spec_file.hpp"

namespace signloc::tool {

std::string besideLog(const std::string& log, const char* name) {
  return (std::filesystem::path(log).parent_path() / name).string();
}

std::string orBesideLog(const std::string& path, const std::string& log, const char* name) {
  return path.empty() ? besideLog(log, name) : path;
}

std::unique_ptr<Detector> makeDetector(const std::string& calib_path, const std::string& spec_path,
                                       const std::string& weights_path, PerfRegistry* perf,
                                       std::string* error) {
  const auto cal = platform::readDetectorCalibration(calib_path);
  if (!cal.ok) {
    *error = cal.error;
    return nullptr;
  }
  const auto spec = platform::readSignSpecFile(spec_path);
  if (!spec.ok) {
    *error = spec.error;
    return nullptr;
  }
  const auto weights = platform::readPerceptronFile(weights_path);
  if (!weights.ok) {
    *error = weights.error;
    return nullptr;
  }
  auto detector = std::make_unique<Detector>();
  const Status s =
      detector->configure(spec.spec, cal.camera, DetectorConfig{}, weights.perceptron, perf);
  if (!s) {
    *error = std::string("detector: ") + s.message() + " (" + calib_path + ", " + spec_path + ")";
    return nullptr;
  }
  return detector;
}

std::string makeOutputDir(const std::string& dir) {
  std::error_code ec;
  std::filesystem::create_directories(dir, ec);
  return ec ? dir + ": cannot create the output directory: " + ec.message() : std::string();
}

std::string writeControlPointErrors(const std::string& path,
                                    const std::vector<platform::ControlPointRecord>& points,
                                    const std::vector<ErrorColumn>& columns) {
  std::FILE* f = std::fopen(path.c_str(), "w");
  if (!f) return path + ": cannot create";
  std::fprintf(f, "name,t");
  for (const ErrorColumn& c : columns) std::fprintf(f, ",%s", c.name.c_str());
  std::fprintf(f, "\n");
  for (std::size_t i = 0; i < points.size(); ++i) {
    std::fprintf(f, "%s,%.3f", points[i].name.c_str(), points[i].t_s);
    for (const ErrorColumn& c : columns) std::fprintf(f, ",%.4f", c.error_m[i]);
    std::fprintf(f, "\n");
  }
  return std::fclose(f) == 0 ? std::string() : path + ": write failed";
}

void printControlPointErrors(const std::vector<platform::ControlPointRecord>& points,
                             const std::vector<ErrorColumn>& columns) {
  std::printf("  %-6s %9s", "point", "t_s");
  for (const ErrorColumn& c : columns) std::printf(" %18s", c.name.c_str());
  std::printf("\n");
  for (std::size_t i = 0; i < points.size(); ++i) {
    std::printf("  %-6s %9.2f", points[i].name.c_str(), points[i].t_s);
    for (const ErrorColumn& c : columns) std::printf(" %18.3f", c.error_m[i]);
    std::printf("\n");
  }
}

sim::ErrorSeries errorSeries(const std::string& label, const std::string& colour,
                             const std::vector<platform::ControlPointRecord>& points,
                             const std::vector<double>& error_m) {
  sim::ErrorSeries s{label, colour, {}, error_m, {}};
  for (const platform::ControlPointRecord& c : points) {
    s.t_s.push_back(c.t_s);
    s.names.push_back(c.name);
  }
  return s;
}

}  // namespace signloc::tool
