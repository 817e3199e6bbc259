// Scenario parser: the shipped paper-5 scenario loads; each malformed field is a clear error.
#include <gtest/gtest.h>

#include <cmath>
#include <string>

#include "signloc/sim/scenario.hpp"
#include "signloc/sim/simulator.hpp"

namespace signloc::sim {
namespace {

const char* kMinimal = R"(name: tiny
control_points:
  - {name: A, x_m: 0.0, y_m: 0.0}
  - {name: B, x_m: 2.0, y_m: 0.0}
path: [A, B, A]
signs:
  - {x_m: 5.0, y_m: 0.0, z_m: 0.9, yaw_deg: 180}
motion:
  max_speed_mps: 0.5
  accel_mps2: 0.3
  turn_rate_radps: 0.6
  turn_accel_radps2: 1.0
robot:
  wheel_radius_left_m: 0.1
  wheel_radius_right_m: 0.1
  track_width_m: 0.4
  nominal_wheel_radius_m: 0.1
  nominal_track_width_m: 0.4
  ticks_per_revolution: 1000
visual_odometry:
  rate_hz: 10
  v_sigma_mps: 0.01
  omega_sigma_radps: 0.01
camera:
  width: 640
  height: 480
  rate_hz: 5
  fx: 500
  fy: 500
  cx: 319.5
  cy: 239.5
  distortion: [0, 0, 0, 0, 0]
  extrinsics: {x_m: 0.2, y_m: 0.0, z_m: 0.5, pitch_deg: -5}
)";

std::string replaced(const std::string& text, const std::string& from, const std::string& to) {
  std::string s = text;
  const std::size_t at = s.find(from);
  EXPECT_NE(at, std::string::npos) << "test bug: '" << from << "' not in the scenario";
  if (at != std::string::npos) s.replace(at, from.size(), to);
  return s;
}

void expectError(const std::string& text, const std::string& needle1,
                 const std::string& needle2 = "") {
  const ScenarioResult r = parseScenario(text, "test.yaml");
  ASSERT_FALSE(r.ok()) << "accepted:\n" << text;
  EXPECT_NE(r.error.find("test.yaml"), std::string::npos) << r.error;
  EXPECT_NE(r.error.find(needle1), std::string::npos) << r.error;
  EXPECT_NE(r.error.find(needle2), std::string::npos) << r.error;
}

TEST(Scenario, MinimalScenarioParses) {
  const ScenarioResult r = parseScenario(kMinimal, "test.yaml");
  ASSERT_TRUE(r.ok()) << r.error;
  EXPECT_EQ(r.scenario.name, "tiny");
  EXPECT_EQ(r.scenario.path.size(), 3u);
  EXPECT_NEAR(r.scenario.signs[0].yaw_rad, M_PI, 1e-12);
  EXPECT_NEAR(r.scenario.camera.pitch_rad, -5.0 * M_PI / 180.0, 1e-12);
  EXPECT_EQ(r.scenario.robot.ticks_per_revolution, 1000);
}

TEST(Scenario, Paper5ReplicatesSection5) {
  const ScenarioResult r = loadScenario(SIGNLOC_SOURCE_DIR "/data/scenarios/paper-5.yaml");
  ASSERT_TRUE(r.ok()) << r.error;
  const Scenario& s = r.scenario;
  ASSERT_EQ(s.control_points.size(), 12u);
  const std::string labels = "ABCDEFGHIJKL";
  for (std::size_t i = 0; i < 12; ++i) {
    EXPECT_EQ(s.control_points[i].name, std::string(1, labels[i]));
    // A 4 x 3 grid labelled row by row, 5 m apart.
    EXPECT_DOUBLE_EQ(s.control_points[i].x_m, 5.0 * static_cast<double>(i % 4));
    EXPECT_DOUBLE_EQ(s.control_points[i].y_m, 10.0 - 5.0 * static_cast<double>(i / 4));
  }
  const std::vector<std::string> path = {"G", "C", "D", "E", "J", "K",
                                         "L", "I", "A", "B", "H", "G"};
  EXPECT_EQ(s.path, path);
  EXPECT_EQ(s.signs.size(), 5u);
  EXPECT_DOUBLE_EQ(s.motion.max_speed_mps, 0.6);
  EXPECT_EQ(s.camera.width, 640);
  EXPECT_EQ(s.camera.height, 480);
}

TEST(Scenario, MissingFileAndBadYaml) {
  const ScenarioResult r = loadScenario("/nonexistent/scenario.yaml");
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.error.find("/nonexistent/scenario.yaml: cannot open"), std::string::npos);
  expectError("name: [unclosed\n", "not valid YAML");
  expectError("", "empty scenario");
  expectError("- just\n- a list\n", "expected a mapping");
}

TEST(Scenario, EachMalformedFieldIsNamed) {
  expectError(replaced(kMinimal, "name: tiny\n", ""), "name: missing");
  expectError(replaced(kMinimal, "max_speed_mps: 0.5", "max_speed_mps: fast"),
              "motion.max_speed_mps: expected a number, got 'fast'");
  expectError(replaced(kMinimal, "max_speed_mps: 0.5", "max_speed_mps: -0.5"),
              "motion.max_speed_mps: must be > 0");
  expectError(replaced(kMinimal, "max_speed_mps: 0.5", "max_speed_mps: .nan"),
              "motion.max_speed_mps: must be finite");
  expectError(replaced(kMinimal, "max_speed_mps: 0.5", "max_sped_mps: 0.5"),
              "motion.max_speed_mps: missing");
  expectError(replaced(kMinimal, "turn_accel_radps2: 1.0", "turn_accel_radps2: 1.0\n  dwel_s: 2"),
              "motion.dwel_s: unknown field");
  expectError(replaced(kMinimal, "  accel_mps2: 0.3\n", ""), "motion.accel_mps2: missing");
  expectError(replaced(kMinimal, "ticks_per_revolution: 1000", "ticks_per_revolution: 10.5"),
              "robot.ticks_per_revolution: expected an integer");
  expectError(replaced(kMinimal, "ticks_per_revolution: 1000", "ticks_per_revolution: 0"),
              "robot.ticks_per_revolution: 0 is outside");
  expectError(replaced(kMinimal, "path: [A, B, A]", "path: [A, Q]"),
              "path[1]: 'Q' is not one of control_points");
  expectError(replaced(kMinimal, "path: [A, B, A]", "path: [A]"), "path: expected a list");
  expectError(replaced(kMinimal, "path: [A, B, A]", "path: [A, A, B]"),
              "path[1]: 'A' repeats the previous point");
  expectError(replaced(kMinimal, "{name: B, x_m: 2.0", "{name: A, x_m: 2.0"),
              "control_points[1].name: 'A' is used twice");
  expectError(replaced(kMinimal, "{name: B, x_m: 2.0, y_m: 0.0}", "{name: B, x_m: 2.0}"),
              "control_points[1].y_m: missing");
  expectError(replaced(kMinimal, "z_m: 0.9, yaw_deg: 180", "z_m: 0.9"),
              "signs[0].yaw_deg: missing");
  expectError(replaced(kMinimal, "distortion: [0, 0, 0, 0, 0]", "distortion: [0, 0, 0]"),
              "camera.distortion: expected 5 plumb_bob coefficients");
  expectError(replaced(kMinimal, "distortion: [0, 0, 0, 0, 0]", "distortion: [0, 0, x, 0, 0]"),
              "camera.distortion[2]: expected a number");
  expectError(replaced(kMinimal, "cx: 319.5", "cx: 9000"), "camera.cx: 9000 is outside");
  expectError(
      replaced(kMinimal, "  extrinsics: {x_m: 0.2, y_m: 0.0, z_m: 0.5, pitch_deg: -5}\n", ""),
      "camera.extrinsics: missing");
  expectError(replaced(kMinimal, "pitch_deg: -5", "pitch_deg: -5, tilt: 3"),
              "camera.extrinsics.tilt: unknown field");
  expectError(
      replaced(kMinimal, "visual_odometry:\n  rate_hz: 10", "visual_odometry:\n  rate_hz: 0"),
      "visual_odometry.rate_hz: 0 is outside");
  expectError(std::string(kMinimal) +
                  "slip:\n  episodes:\n    - {start_s: 1.0, duration_s: -2, left: 0.1, right: 0}\n",
              "slip.episodes[0].duration_s: must be > 0");
  expectError(std::string(kMinimal) + "slip: 3\n", "slip: expected a mapping");
  expectError(std::string(kMinimal) + "colour: red\n", "colour: unknown field");
}

TEST(Scenario, ErrorsCarryTheLineNumber) {
  const ScenarioResult r =
      parseScenario(replaced(kMinimal, "max_speed_mps: 0.5", "max_speed_mps: fast"), "t.yaml");
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.error.find("t.yaml:9:"), std::string::npos) << r.error;
}

}  // namespace
}  // namespace signloc::sim

namespace signloc::sim {
namespace {

TEST(Scenario, KidnappedVariantExtendsPaper5) {
  const ScenarioResult r =
      loadScenario(SIGNLOC_SOURCE_DIR "/data/scenarios/paper-5-kidnapped.yaml");
  ASSERT_TRUE(r.ok()) << r.error;
  EXPECT_EQ(r.scenario.name, "paper-5-kidnapped");
  EXPECT_EQ(r.scenario.control_points.size(), 12u);  // from paper-5.yaml
  EXPECT_TRUE(r.scenario.kidnap.enabled);
  EXPECT_EQ(r.scenario.kidnap.after_path_index, 7);
  const ScenarioResult missing = parseScenario("extends: nope.yaml\n", "/tmp/x/child.yaml");
  ASSERT_FALSE(missing.ok());
  EXPECT_NE(missing.error.find("child.yaml:1: extends: cannot open"), std::string::npos)
      << missing.error;
}

TEST(Scenario, KidnapFieldsAreChecked) {
  const std::string k =
      std::string(kMinimal) + "kidnap: {after_path_index: 5, x_m: 1, y_m: 1, yaw_deg: 0}\n";
  expectError(k, "kidnap.after_path_index: 5 is outside");
  expectError(
      std::string(kMinimal) + "kidnap: {after_path_index: 0.5, x_m: 1, y_m: 1, yaw_deg: 0}\n",
      "kidnap.after_path_index: expected an integer");
  expectError(std::string(kMinimal) + "kidnap: {after_path_index: 0, y_m: 1, yaw_deg: 0}\n",
              "kidnap.x_m: missing");
}

TEST(Simulator, KidnappingMovesTheTruthButNotTheOdometry) {
  ScenarioResult r = parseScenario(
      std::string(kMinimal) + "kidnap: {after_path_index: 1, x_m: 1.0, y_m: 3.0, yaw_deg: 90}\n",
      "test.yaml");
  ASSERT_TRUE(r.ok()) << r.error;
  const SimulationResult s = simulate(r.scenario, 1);
  ASSERT_GT(s.kidnap_t_s, 0.0);
  // Find the jump in the truth; the wheels do not turn across it.
  bool found = false;
  for (std::size_t i = 1; i < s.truth.size(); ++i) {
    const double d = std::hypot(s.truth[i].pose.x_m - s.truth[i - 1].pose.x_m,
                                s.truth[i].pose.y_m - s.truth[i - 1].pose.y_m);
    if (d > 0.5) {
      found = true;
      EXPECT_NEAR(s.truth[i].t_s, s.kidnap_t_s, 1e-9);
      EXPECT_NEAR(s.truth[i].pose.x_m, 1.0, 1e-12);
      EXPECT_NEAR(s.truth[i].pose.y_m, 3.0, 1e-12);
      EXPECT_NEAR(s.truth[i].pose.yaw_rad, M_PI / 2, 1e-12);
      EXPECT_DOUBLE_EQ(s.truth[i].wheel_left_rad, s.truth[i - 1].wheel_left_rad);
      EXPECT_DOUBLE_EQ(s.truth[i].wheel_right_rad, s.truth[i - 1].wheel_right_rad);
    }
  }
  EXPECT_TRUE(found);
}

}  // namespace
}  // namespace signloc::sim
