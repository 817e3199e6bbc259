// `signloc` — command-line tool: one subcommand per job (see `signloc --help`).
#include <cstdio>
#include <memory>

#include "signloc/build_config.hpp"
#include "signloc/platform/clock.hpp"
#include "tool.hpp"

int main(int argc, char** argv) {
  using namespace signloc;
  // Counters live for the whole run; allocated once here, before any real-time work.
  auto perf = std::make_unique<PerfRegistry>(&platform::monotonicNowNs);
  tool::ToolContext ctx;
  ctx.perf = perf.get();

  CLI::App app{"signloc " SIGNLOC_VERSION_STRING
               " — localize a mobile robot from identical traffic signs and odometry"};
  app.require_subcommand(1);
  app.set_version_flag("--version", SIGNLOC_VERSION_STRING);
  app.add_flag("--profile", ctx.profile, "Print the profiling counters after the command");
  tool::registerAllCommands(app, ctx);

  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    // app.exit prints help / the error; --help and --version are successes (0), every usage
    // error is kExitUsage (CLI11's own codes would be 105, 106, ...).
    return app.exit(e) == 0 ? tool::kExitOk : tool::kExitUsage;
  }
  if (ctx.profile) {
    static char report[16384];
    perf->writeReport(report, sizeof report);
    std::fputs(report, stdout);
  }
  return ctx.exit_code;
}
