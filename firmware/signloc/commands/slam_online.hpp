// `signloc slam LOG --online`: the core's FastSLAM (signloc/slam/fastslam.hpp, through
// firmware::SlamMapper, the same wiring as signlocd's `localization: mode: slam`) run once over
// the recording at its own pace, as the robot would run it, instead of the offline pose graph.
#pragma once

#include <string>

#include <CLI/CLI.hpp>

#include "signloc/platform/run_files.hpp"
#include "slam_mapper.hpp"
#include "tool.hpp"

namespace signloc::tool {

/// Adds --online, --particles, --seed and --noise-scale to the slam subcommand.
void addOnlineSlamOptions(CLI::App* cmd);
/// Whether --online was given.
bool onlineSlamRequested();
/// Runs the mapper over `log`, writes out_dir/{map.yaml, trajectory.tum, fig7.svg} and prints
/// the summary and each sign; `*map` receives the map. Returns an exit code (kExitBadInput for
/// a file the mapper cannot use, naming it).
int runOnlineSlam(ToolContext& ctx, const std::string& log, const firmware::SlamMapperFiles& files,
                  const std::string& out_dir, platform::SignMap* map);

}  // namespace signloc::tool
