// `signlocd` — onboard daemon: live localization and recording (filled in by the platform
// issue). Until then it only validates its command line and reports that it has no backend.
#include <cstdio>

#include <CLI/CLI.hpp>

#include "signloc/build_config.hpp"

int main(int argc, char** argv) {
  CLI::App app{"signlocd " SIGNLOC_VERSION_STRING " — onboard localization daemon"};
  std::string config_path;
  app.add_option("--config", config_path, "Onboard configuration (YAML)")->required();
  app.set_version_flag("--version", SIGNLOC_VERSION_STRING);
  CLI11_PARSE(app, argc, argv);
  std::fprintf(stderr, "signlocd: %s: live localization is not implemented in this build\n",
               config_path.c_str());
  return 1;
}
