// `signloc log-info LOG.mcap` — reads a recording end to end and prints its channels, message
// counts and time span, and every problem found (damaged chunks, truncation, undecodable
// messages). Exit 0: clean; 1: damaged but the readable part was read; 3: not readable at all.
#include <cstdio>
#include <map>
#include <string>

#include "signloc/platform/recording.hpp"
#include "tool.hpp"

namespace signloc::tool {

namespace {

const char* topicOf(platform::RecordingEvent::Kind k) {
  switch (k) {
    case platform::RecordingEvent::Kind::kFrame:
      return platform::kTopicCameraImage;
    case platform::RecordingEvent::Kind::kWheelTicks:
      return platform::kTopicWheelTicks;
    case platform::RecordingEvent::Kind::kVisualOdometry:
      return platform::kTopicVisualOdometry;
    case platform::RecordingEvent::Kind::kControlPoint:
      return platform::kTopicControlPoint;
    case platform::RecordingEvent::Kind::kGroundTruth:
      return platform::kTopicGroundTruthPose;
    case platform::RecordingEvent::Kind::kGroundFrame:
      return platform::kTopicGroundImage;
  }
  return "?";
}

int runLogInfo(const std::string& path) {
  platform::RecordingReader reader;
  const platform::McapResult opened = reader.open(path);
  if (!opened.ok()) {
    std::fprintf(stderr, "log-info: %s\n", opened.error.c_str());
    return kExitBadInput;
  }
  struct Stat {
    std::uint64_t count = 0, first_ns = 0, last_ns = 0;
  };
  std::map<std::string, Stat> stats;
  platform::RecordingEvent ev;
  while (reader.next(&ev)) {
    Stat& s = stats[topicOf(ev.kind)];
    if (s.count == 0) s.first_ns = ev.stamp_ns;
    s.last_ns = ev.stamp_ns;
    ++s.count;
  }
  std::printf("log-info: %s\n", path.c_str());
  std::printf("  summary        %s\n", reader.mcap().hasSummary() ? "present, CRC ok" : "absent");
  std::printf("  chunks         %zu (%zu skipped as damaged)\n", reader.mcap().chunkCount(),
              reader.mcap().chunksSkipped());
  std::printf("  %-24s %10s %12s %12s\n", "topic", "messages", "first_s", "last_s");
  for (const auto& [topic, s] : stats)
    std::printf("  %-24s %10llu %12.3f %12.3f\n", topic.c_str(),
                static_cast<unsigned long long>(s.count), static_cast<double>(s.first_ns) * 1e-9,
                static_cast<double>(s.last_ns) * 1e-9);
  if (reader.ignored() > 0)
    std::printf("  (%llu messages on other topics ignored)\n",
                static_cast<unsigned long long>(reader.ignored()));
  const std::vector<std::string> issues = reader.issues();
  std::printf("  issues         %zu\n", issues.size());
  for (const std::string& i : issues) std::printf("    %s\n", i.c_str());
  return issues.empty() ? kExitOk : kExitFailure;
}

}  // namespace

void registerLogInfoCommand(CLI::App& app, ToolContext& ctx) {
  auto* cmd = app.add_subcommand("log-info", "Check a recording (MCAP): channels, counts, damage");
  static std::string path;
  cmd->add_option("log", path, "Recording (.mcap)")->required();
  cmd->callback([&ctx] { ctx.exit_code = runLogInfo(path); });
}

}  // namespace signloc::tool
