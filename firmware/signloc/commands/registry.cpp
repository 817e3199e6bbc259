#include "tool.hpp"

namespace signloc::tool {

void registerAllCommands(CLI::App& app, ToolContext& ctx) {
  static constexpr RegisterCommandFn kCommands[] = {
      registerSelfcheckCommand,
      registerBenchCommand,
      registerFeaturesCommand,
      registerSimulateCommand,
      registerLogInfoCommand,
      registerOdometryCommand,
      registerLocalizeCommand,
      registerRenderCommand,
      registerTrainCommand,
      registerDetectCommand,
  };
  for (RegisterCommandFn add : kCommands) add(app, ctx);
}

}  // namespace signloc::tool
