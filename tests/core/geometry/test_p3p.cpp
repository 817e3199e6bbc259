#include "signloc/geometry/p3p.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>

#include "alloc_counter.hpp"
#include "p3p_problems.hpp"

namespace signloc {
namespace {

using test::P3PProblem;
using test::P3PProblemGenerator;

// Every returned solution must be a proper rotation that maps each point onto its bearing, in
// front of the camera, without NaN.
void expectValidSolutions(const P3PProblem& p, const std::array<CameraPose, 4>& sols, int n) {
  ASSERT_GE(n, 0);
  ASSERT_LE(n, 4);
  for (int k = 0; k < n; ++k) {
    const CameraPose& s = sols[static_cast<std::size_t>(k)];
    ASSERT_TRUE(s.R.allFinite() && s.t.allFinite());
    EXPECT_LT((s.R.transpose() * s.R - Eigen::Matrix3d::Identity()).norm(), 1e-8);
    EXPECT_NEAR(s.R.determinant(), 1.0, 1e-8);
    for (int i = 0; i < 3; ++i) {
      const Eigen::Vector3d x = s.R * p.points[static_cast<std::size_t>(i)] + s.t;
      EXPECT_GT(x.z(), 0.0);
      EXPECT_LT((x.normalized() - p.bearings[static_cast<std::size_t>(i)]).norm(), 1e-8);
    }
    for (int j = 0; j < k; ++j) {  // no duplicates
      const CameraPose& o = sols[static_cast<std::size_t>(j)];
      EXPECT_GT((o.R - s.R).norm() + (o.t - s.t).norm(), 1e-9);
    }
  }
}

struct SetStats {
  int problems = 0;
  int found = 0;
  int empty = 0;
  int solutions = 0;
  int with_four = 0;
};

template <typename Make>
SetStats runSet(int problems, std::uint64_t seed, Make make) {
  P3PProblemGenerator gen(seed);
  SetStats st;
  std::array<CameraPose, 4> sols;
  for (int k = 0; k < problems; ++k) {
    const P3PProblem p = make(gen);
    const int n = solveP3P(p.bearings, p.points, sols);
    expectValidSolutions(p, sols, n);
    bool found = false;
    for (int i = 0; i < n; ++i)
      found |= test::matchesGroundTruth(sols[static_cast<std::size_t>(i)].R,
                                        sols[static_cast<std::size_t>(i)].t, p);
    ++st.problems;
    st.found += found ? 1 : 0;
    st.empty += n == 0 ? 1 : 0;
    st.solutions += n;
    st.with_four += n == 4 ? 1 : 0;
  }
  return st;
}

TEST(P3P, GeneralSetFindsGroundTruthEveryTime) {
  const SetStats st = runSet(20000, 1, [](P3PProblemGenerator& g) { return g.general(); });
  EXPECT_EQ(st.found, st.problems);
  EXPECT_EQ(st.empty, 0);
  // All four real solutions occur in general problems and must be returned.
  EXPECT_GT(st.with_four, 0);
}

TEST(P3P, SignSetFindsGroundTruthEveryTime) {
  const SetStats st = runSet(20000, 2, [](P3PProblemGenerator& g) { return g.sign(); });
  EXPECT_EQ(st.found, st.problems);
  EXPECT_EQ(st.empty, 0);
  // Weak perspective: two (Necker) solutions nearly always.
  EXPECT_GT(st.solutions, 3 * st.problems / 2);
}

TEST(P3P, SignAtFrontalAndEdgeCasesOfTheRange) {
  // Head-on at 30 m in the image centre (all depths equal: the quartic's worst cluster in the
  // textbook variable), and at 2 m, and yawed 60 deg with zero pitch (v ~ 1 Necker pairs).
  for (double range : {2.0, 30.0}) {
    for (double yaw_deg : {0.0, 60.0, -60.0}) {
      P3PProblem p;
      p.points = test::signCorners();
      p.R = Eigen::AngleAxisd(yaw_deg * 3.14159265358979323846 / 180.0, Eigen::Vector3d::UnitY())
                .toRotationMatrix() *
            Eigen::Matrix3d(Eigen::Vector3d(1.0, -1.0, -1.0).asDiagonal());
      p.t = Eigen::Vector3d(0.0, 0.0, range);
      test::finishProblem(p);
      std::array<CameraPose, 4> sols;
      const int n = solveP3P(p.bearings, p.points, sols);
      expectValidSolutions(p, sols, n);
      bool found = false;
      for (int i = 0; i < n; ++i)
        found |= test::matchesGroundTruth(sols[static_cast<std::size_t>(i)].R,
                                          sols[static_cast<std::size_t>(i)].t, p);
      EXPECT_TRUE(found) << "range " << range << " yaw " << yaw_deg << " n " << n;
    }
  }
}

TEST(P3P, AcceptsNonUnitBearings) {
  P3PProblemGenerator gen(3);
  P3PProblem p = gen.sign();
  for (int i = 0; i < 3; ++i) p.bearings[static_cast<std::size_t>(i)] *= 3.0 + i;
  std::array<CameraPose, 4> sols;
  const int n = solveP3P(p.bearings, p.points, sols);
  bool found = false;
  for (int i = 0; i < n; ++i)
    found |= test::matchesGroundTruth(sols[static_cast<std::size_t>(i)].R,
                                      sols[static_cast<std::size_t>(i)].t, p);
  EXPECT_TRUE(found);
}

// Degenerate inputs give 0 and leave no NaN anywhere in the output.
class P3PDegenerate : public ::testing::Test {
 protected:
  void SetUp() override {
    P3PProblemGenerator gen(4);
    base_ = gen.general();
    for (auto& s : sols_) s = CameraPose{Eigen::Matrix3d::Zero(), Eigen::Vector3d::Zero()};
  }
  void expectNoSolution(const P3PProblem& p) {
    EXPECT_EQ(solveP3P(p.bearings, p.points, sols_), 0);
    for (const auto& s : sols_) EXPECT_TRUE(s.R.allFinite() && s.t.allFinite());
  }
  P3PProblem base_;
  std::array<CameraPose, 4> sols_;
};

TEST_F(P3PDegenerate, CollinearPoints) {
  P3PProblem p = base_;
  p.points[2] = p.points[0] + 0.37 * (p.points[1] - p.points[0]);
  test::finishProblem(p);
  expectNoSolution(p);
}

TEST_F(P3PDegenerate, CoincidentPoints) {
  P3PProblem p = base_;
  p.points[1] = p.points[0];
  test::finishProblem(p);
  expectNoSolution(p);
}

TEST_F(P3PDegenerate, CoincidentBearings) {
  P3PProblem p = base_;
  p.bearings[2] = p.bearings[1];
  expectNoSolution(p);
}

TEST_F(P3PDegenerate, ParallelBearingsOfDifferentLength) {
  P3PProblem p = base_;
  p.bearings[0] = 2.5 * p.bearings[2];
  expectNoSolution(p);
}

TEST_F(P3PDegenerate, PointsBehindTheCamera) {
  // The same problem mirrored through the camera centre: every bearing points backwards.
  P3PProblem p = base_;
  for (auto& b : p.bearings) b = -b;
  expectNoSolution(p);
  // And a scene placed behind the camera (z < 0), bearings toward it.
  P3PProblem q = base_;
  q.t.z() -= 100.0;
  test::finishProblem(q);
  for (int i = 0; i < 3; ++i) ASSERT_LT(q.bearings[static_cast<std::size_t>(i)].z(), 0.0);
  expectNoSolution(q);
}

TEST_F(P3PDegenerate, NonFiniteAndZeroInput) {
  const double nan = std::numeric_limits<double>::quiet_NaN();
  const double inf = std::numeric_limits<double>::infinity();
  for (int i = 0; i < 3; ++i) {
    P3PProblem p = base_;
    p.bearings[static_cast<std::size_t>(i)].y() = nan;
    expectNoSolution(p);
    p = base_;
    p.points[static_cast<std::size_t>(i)].x() = nan;
    expectNoSolution(p);
    p = base_;
    p.points[static_cast<std::size_t>(i)].z() = inf;
    expectNoSolution(p);
    p = base_;
    p.bearings[static_cast<std::size_t>(i)].setZero();
    expectNoSolution(p);
  }
  P3PProblem p = base_;
  for (auto& x : p.points) x.setZero();
  expectNoSolution(p);
}

TEST(P3P, NoHeapAllocations) {
  P3PProblemGenerator gen(5);
  const P3PProblem a = gen.general();
  const P3PProblem b = gen.sign();
  std::array<CameraPose, 4> sols;
  int n = 0;
  SIGNLOC_EXPECT_NO_ALLOCATIONS(n += solveP3P(a.bearings, a.points, sols);
                                n += solveP3P(b.bearings, b.points, sols));
  EXPECT_GT(n, 0);
}

}  // namespace
}  // namespace signloc
