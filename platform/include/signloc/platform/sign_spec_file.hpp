// Reading the sign specification file (data/signs/parking-e.yaml; format documented there).
#pragma once

#include <string>

#include "signloc/detector/sign_spec.hpp"

namespace signloc::platform {

/// Result of reading a file: ok, or an error message that names the file and the problem.
struct SignSpecResult {
  bool ok = false;
  SignSpec spec;
  std::string error;  ///< "<path>: <problem>" when !ok
};

/// Parses a sign spec YAML file. Every field is required; unknown `format`/`version`, missing or
/// non-numeric fields, colours outside 0..255 and inconsistent geometry (SignSpec::validate) are
/// errors. Never throws.
SignSpecResult readSignSpecFile(const std::string& path);
/// Same, from YAML text; `name` is used in messages in place of the path.
SignSpecResult parseSignSpec(const std::string& yaml_text, const std::string& name);

/// Default location of the shipped spec relative to the source tree (for tools and tests).
inline constexpr const char* kDefaultSignSpecRelativePath = "data/signs/parking-e.yaml";

}  // namespace signloc::platform
