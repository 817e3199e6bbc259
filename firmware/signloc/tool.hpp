// Shared state of the `signloc` command-line tool and the subcommand registry.
#pragma once

#include <CLI/CLI.hpp>

#include "signloc/profiling.hpp"

namespace signloc::tool {

struct ToolContext {
  bool profile = false;          ///< --profile: print the counter report after the command
  PerfRegistry* perf = nullptr;  ///< counters for this run (monotonic clock)
  int exit_code = 0;             ///< set by the subcommand that ran
};

/// Adds one subcommand to `app`; its callback stores its result in ctx.exit_code.
using RegisterCommandFn = void (*)(CLI::App& app, ToolContext& ctx);

/// Every subcommand, in the order `signloc --help` lists them (see commands/registry.cpp).
void registerAllCommands(CLI::App& app, ToolContext& ctx);

// One declaration per subcommand (commands/<name>.cpp).
void registerSelfcheckCommand(CLI::App& app, ToolContext& ctx);
void registerBenchCommand(CLI::App& app, ToolContext& ctx);  ///< `bench <what>` group
void registerRenderCommand(CLI::App& app, ToolContext& ctx);
void registerTrainCommand(CLI::App& app, ToolContext& ctx);
void registerDetectCommand(CLI::App& app, ToolContext& ctx);
void registerFeaturesCommand(CLI::App& app, ToolContext& ctx);
// `bench` sub-subcommands (listed in commands/bench.cpp; `app` is the `bench` group).
void registerBenchPfCommand(CLI::App& bench, ToolContext& ctx);
void registerSimulateCommand(CLI::App& app, ToolContext& ctx);
void registerLogInfoCommand(CLI::App& app, ToolContext& ctx);
void registerOdometryCommand(CLI::App& app, ToolContext& ctx);
void registerVisualOdometryCommand(CLI::App& app, ToolContext& ctx);
void registerLocalizeCommand(CLI::App& app, ToolContext& ctx);
void registerMapCommand(CLI::App& app, ToolContext& ctx);
void registerSlamCommand(CLI::App& app, ToolContext& ctx);

/// Exit codes shared by all subcommands.
inline constexpr int kExitOk = 0;
inline constexpr int kExitFailure = 1;   ///< the command ran and found a problem
inline constexpr int kExitUsage = 2;     ///< bad flags or subcommand (main maps CLI11's errors)
inline constexpr int kExitBadInput = 3;  ///< an input file is missing, corrupt or malformed

/// The sign spec shipped in the source tree (default of --sign).
inline constexpr const char* kSourceDirSignSpec = SIGNLOC_SOURCE_DIR "/data/signs/parking-e.yaml";
/// The shipped perceptron weights (default of --weights).
inline constexpr const char* kSourceDirPerceptron =
    SIGNLOC_SOURCE_DIR "/data/detector/perceptron.txt";

}  // namespace signloc::tool
