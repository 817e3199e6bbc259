#include "tool.hpp"

namespace signloc::tool {

void registerAllCommands(CLI::App& app, ToolContext& ctx) {
  // One subcommand per line, in `signloc --help` order.
  // clang-format off
  static constexpr RegisterCommandFn kCommands[] = {
      registerSelfcheckCommand,
      registerBenchCommand,
      registerFeaturesCommand,
      registerSimulateCommand,
      registerLogInfoCommand,
      registerOdometryCommand,
      registerVisualOdometryCommand,
      registerLocalizeCommand,
      registerMapCommand,
      registerSlamCommand,
      registerRenderCommand,
      registerTrainCommand,
      registerDetectCommand,
  };
  // clang-format on
  for (RegisterCommandFn add : kCommands) add(app, ctx);
}

}  // namespace signloc::tool
