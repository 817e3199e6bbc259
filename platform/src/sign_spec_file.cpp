#include "signloc/platform/sign_spec_file.hpp"

#include <yaml-cpp/yaml.h>

#include <cmath>
#include <fstream>
#include <sstream>

namespace signloc::platform {

namespace {

struct ParseError {
  std::string message;
};

YAML::Node need(const YAML::Node& parent, const char* key, const std::string& where) {
  if (!parent.IsMap()) throw ParseError{where + " must be a mapping"};
  YAML::Node n = parent[key];
  if (!n) throw ParseError{"missing field '" + where + "." + key + "'"};
  return n;
}

double needNumber(const YAML::Node& parent, const char* key, const std::string& where) {
  YAML::Node n = need(parent, key, where);
  double v = 0.0;
  if (!n.IsScalar() || !YAML::convert<double>::decode(n, v) || !std::isfinite(v))
    throw ParseError{"field '" + where + "." + key + "' must be a finite number"};
  return v;
}

Rgb8 needRgb(const YAML::Node& parent, const char* key, const std::string& where) {
  YAML::Node n = need(parent, key, where);
  if (!n.IsSequence() || n.size() != 3)
    throw ParseError{"field '" + where + "." + key + "' must be a list of 3 integers 0..255"};
  int c[3];
  for (int i = 0; i < 3; ++i) {
    if (!n[i].IsScalar() || !YAML::convert<int>::decode(n[i], c[i]) || c[i] < 0 || c[i] > 255)
      throw ParseError{"field '" + where + "." + key + "' must be a list of 3 integers 0..255"};
  }
  return Rgb8{static_cast<std::uint8_t>(c[0]), static_cast<std::uint8_t>(c[1]),
              static_cast<std::uint8_t>(c[2])};
}

}  // namespace

SignSpecResult parseSignSpec(const std::string& yaml_text, const std::string& name) {
  SignSpecResult r;
  try {
    YAML::Node root = YAML::Load(yaml_text);
    if (!root || !root.IsMap()) throw ParseError{"not a YAML mapping (empty or wrong file?)"};
    YAML::Node format = need(root, "format", "root");
    if (!format.IsScalar() || format.as<std::string>() != "signloc-sign-spec")
      throw ParseError{"field 'format' must be 'signloc-sign-spec'"};
    const double version = needNumber(root, "version", "root");
    if (version != 1.0) throw ParseError{"unsupported version (this build reads version 1)"};
    YAML::Node disc = need(root, "disc", "root");
    YAML::Node e = need(root, "letter_e", "root");
    SignSpec s;
    s.disc_radius_m = needNumber(disc, "radius_m", "disc");
    s.white_radius_m = needNumber(disc, "white_radius_m", "disc");
    s.ring = needRgb(disc, "ring_rgb", "disc");
    s.white = needRgb(disc, "white_rgb", "disc");
    s.e_width_m = needNumber(e, "width_m", "letter_e");
    s.e_height_m = needNumber(e, "height_m", "letter_e");
    s.stroke_m = needNumber(e, "stroke_m", "letter_e");
    s.middle_arm_length_m = needNumber(e, "middle_arm_length_m", "letter_e");
    s.black = needRgb(e, "rgb", "letter_e");
    const Status st = s.validate();
    if (!st) throw ParseError{std::string("inconsistent geometry: ") + st.message()};
    r.spec = s;
    r.ok = true;
  } catch (const ParseError& e) {
    r.error = name + ": " + e.message;
  } catch (const YAML::Exception& e) {
    r.error = name + ": malformed YAML: " + e.what();
  } catch (const std::exception& e) {
    r.error = name + ": " + e.what();
  }
  return r;
}

SignSpecResult readSignSpecFile(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) {
    SignSpecResult r;
    r.error = path + ": cannot open sign spec file";
    return r;
  }
  std::ostringstream ss;
  ss << in.rdbuf();
  return parseSignSpec(ss.str(), path);
}

}  // namespace signloc::platform
