// PatternGenerator: playback equals the Pattern on the cycle, derivatives are consistent,
// commands are smooth, perturbations decay, capacity is enforced.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>
#include <vector>

#include "pcpg/math.hpp"
#include "pcpg/pattern_generator.hpp"
#include "test_patterns.hpp"

namespace {

using pcpg::GeneratorCapacity;
using pcpg::PatternGenerator;
using pcpg::Result;
using Ptr = std::shared_ptr<const pcpg::Pattern>;

double phase_distance(double a, double b) { return std::abs(pcpg::wrap_pi(a - b)); }

struct Recorded {
  std::vector<Eigen::VectorXd> q, qd, qdd;
  std::vector<double> phase, radius, frequency;
};

/// Steps n times, calling command(k) before step k; records the outputs after each step.
template <class Command>
Recorded record(PatternGenerator& g, int n, Command command) {
  Recorded r;
  for (int k = 0; k < n; ++k) {
    command(k);
    EXPECT_EQ(g.step(), Result::Ok);
    r.q.emplace_back(g.position());
    r.qd.emplace_back(g.velocity());
    r.qdd.emplace_back(g.acceleration());
    r.phase.push_back(g.phase());
    r.radius.push_back(g.radius());
    r.frequency.push_back(g.frequency());
  }
  return r;
}

TEST(Generator, OutputEqualsPatternEvaluateOnTheCycle) {
  const Ptr p = pcpg_test::random_pattern(3, 5, 11);
  PatternGenerator g(p, 1e-3);
  EXPECT_EQ(g.channels(), 3);
  EXPECT_EQ(g.phase(), 0.0);
  for (int c = 0; c < 3; ++c) EXPECT_NEAR(g.position()[c], p->evaluate(c, 0.0), 1e-14);
  double worst = 0.0, worst_phase = 0.0;
  for (int k = 1; k <= 20000; ++k) {
    ASSERT_EQ(g.step(), Result::Ok);
    for (int c = 0; c < 3; ++c) worst = std::max(worst, std::abs(g.position()[c] - p->evaluate(c, g.phase())));
    worst_phase = std::max(worst_phase, phase_distance(g.phase(), p->fundamental() * k * 1e-3));
    ASSERT_GE(g.phase(), 0.0);
    ASSERT_LT(g.phase(), 2.0 * pcpg::kPi);
  }
  EXPECT_LT(worst, 1e-12);
  EXPECT_LT(worst_phase, 1e-9);
  EXPECT_NEAR(g.time(), 20.0, 1e-9);
  EXPECT_DOUBLE_EQ(g.radius(), 1.0);
  EXPECT_DOUBLE_EQ(g.frequency(), p->fundamental());
}

TEST(Generator, DerivativesMatchFiniteDifferences) {
  const Ptr p = pcpg_test::random_pattern(2, 3, 5, 2.0 * pcpg::kPi * 0.5);
  const double dt = 1e-3;
  PatternGenerator g(p, dt);
  ASSERT_EQ(g.reset(0.3, 0.5), Result::Ok);  // soft start: the radius moves too
  const Recorded r = record(g, 6000, [&](int k) {
    if (k == 1000) g.set_frequency_scale(1.6);
    if (k == 2000) g.set_amplitude_scale(0.4);
    if (k == 2500) g.set_offset(1, 0.3);
    if (k == 3000) g.set_amplitude_scale(0, 1.5);
    if (k == 4000) g.set_frequency_scale(0.7);
  });
  // A new command target makes the filters' (and so the output's) acceleration jump by design,
  // which a central difference smears over the neighbouring samples: those are left out.
  auto near_command = [](size_t k) {
    for (size_t at : {1000u, 2000u, 2500u, 3000u, 4000u})
      if (k + 2 >= at && k <= at + 1) return true;
    return false;
  };
  double err_v = 0.0, err_a = 0.0, max_v = 0.0, max_a = 0.0;
  for (size_t k = 1; k + 1 < r.q.size(); ++k) {
    if (near_command(k)) continue;
    for (int c = 0; c < 2; ++c) {
      const double fd_v = (r.q[k + 1][c] - r.q[k - 1][c]) / (2.0 * dt);
      const double fd_a = (r.qd[k + 1][c] - r.qd[k - 1][c]) / (2.0 * dt);
      err_v = std::max(err_v, std::abs(fd_v - r.qd[k][c]));
      err_a = std::max(err_a, std::abs(fd_a - r.qdd[k][c]));
      max_v = std::max(max_v, std::abs(r.qd[k][c]));
      max_a = std::max(max_a, std::abs(r.qdd[k][c]));
    }
  }
  // Central differences are O(dt^2): (w dt)^2 / 6 ~ 1e-5 relative for these frequencies.
  EXPECT_LT(err_v, 1e-4 * max_v) << "velocity error " << err_v << " of " << max_v;
  EXPECT_LT(err_a, 1e-4 * max_a) << "acceleration error " << err_a << " of " << max_a;
}

TEST(Generator, FrequencyScaleChangeIsSmooth) {
  const Ptr p = pcpg_test::random_pattern(2, 4, 21);
  const double dt = 1e-3, w0 = p->fundamental();
  PatternGenerator g(p, dt);
  const Recorded before = record(g, 2000, [](int) {});
  const Recorded change = record(g, 4000, [&](int k) {
    if (k == 0) {
      EXPECT_EQ(g.set_frequency_scale(2.0), Result::Ok);
    }
  });
  const Recorded after = record(g, 2000, [](int) {});
  // The frequency follows a critically damped filter: no jump, monotonic, settles on 2 w0.
  double prev = before.frequency.back(), worst_jump = 0.0;
  for (double f : change.frequency) {
    EXPECT_GE(f, prev - 1e-12);
    worst_jump = std::max(worst_jump, f - prev);
    prev = f;
  }
  EXPECT_LT(worst_jump, 0.01 * w0);
  EXPECT_NEAR(after.frequency.back(), 2.0 * w0, 1e-6 * w0);
  // Position and velocity stay continuous; acceleration stays within what the new speed needs.
  auto max_abs = [](const std::vector<Eigen::VectorXd>& v) {
    double m = 0.0;
    for (const auto& x : v) m = std::max(m, x.cwiseAbs().maxCoeff());
    return m;
  };
  const double v_max = std::max(max_abs(change.qd), max_abs(after.qd));
  const double a_max_after = max_abs(after.qdd);
  const double a_max_change = max_abs(change.qdd);
  EXPECT_LT(a_max_change, 1.25 * a_max_after);
  std::vector<Eigen::VectorXd> q = before.q, qd = before.qd;
  q.insert(q.end(), change.q.begin(), change.q.end());
  qd.insert(qd.end(), change.qd.begin(), change.qd.end());
  for (size_t k = 1; k < q.size(); ++k) {
    ASSERT_LE((q[k] - q[k - 1]).cwiseAbs().maxCoeff(), 1.01 * v_max * dt) << k;
    ASSERT_LE((qd[k] - qd[k - 1]).cwiseAbs().maxCoeff(), 1.01 * a_max_after * dt) << k;
  }
  // Stopping: scale 0 brings the phase to rest.
  ASSERT_EQ(g.set_frequency_scale(0.0), Result::Ok);
  for (int k = 0; k < 5000; ++k) g.step();
  const double phi = g.phase();
  for (int k = 0; k < 100; ++k) g.step();
  EXPECT_LT(phase_distance(g.phase(), phi), 1e-6);
  EXPECT_LT(g.frequency(), 1e-6 * w0);
}

TEST(Generator, AmplitudeAndOffsetCommandsSettle) {
  const Ptr p = pcpg_test::random_pattern(3, 3, 4);
  PatternGenerator g(p, 1e-3);
  ASSERT_EQ(g.set_amplitude_scale(0.5), Result::Ok);
  ASSERT_EQ(g.set_amplitude_scale(2, 1.5), Result::Ok);
  ASSERT_EQ(g.set_offset(1, -0.25), Result::Ok);
  // Just after the command nothing jumps.
  const Eigen::VectorXd q0 = g.position();
  g.step();
  EXPECT_LT((g.position() - q0).cwiseAbs().maxCoeff(), 0.01);
  for (int k = 0; k < 5000; ++k) g.step();
  const double scale[3] = {0.5, 0.5, 1.5}, offset[3] = {0.0, -0.25, 0.0};
  for (int c = 0; c < 3; ++c) {
    const double base = p->channel(c).offset;
    const double expected = base + offset[c] + scale[c] * (p->evaluate(c, g.phase()) - base);
    EXPECT_NEAR(g.position()[c], expected, 1e-6) << c;
  }
}

TEST(Generator, RadiusPerturbationDecaysBackToTheCycle) {
  const Ptr p = pcpg_test::random_pattern(2, 3, 8);
  pcpg::GeneratorOptions options;
  options.gamma = 8.0;
  PatternGenerator g(p, 1e-3, options);
  for (int k = 0; k < 500; ++k) g.step();
  for (double push : {-0.6, +0.8}) {
    ASSERT_EQ(g.perturb(0.0, push), Result::Ok);
    EXPECT_NEAR(g.radius(), 1.0 + push, 1e-12);
    double prev = std::abs(g.radius() - 1.0);
    for (int k = 0; k < 2000; ++k) {
      g.step();
      const double now = std::abs(g.radius() - 1.0);
      ASSERT_LE(now, prev + 1e-15);  // monotonic return
      prev = now;
    }
    // Linearised rate 2 gamma: after 2 s, e^-32 of the push remains.
    EXPECT_LT(std::abs(g.radius() - 1.0), 1e-9);
    for (int c = 0; c < 2; ++c) EXPECT_NEAR(g.position()[c], p->evaluate(c, g.phase()), 1e-8);
  }
  // A phase push shifts the cycle and stays (the cycle has no preferred phase).
  const double phi = g.phase();
  ASSERT_EQ(g.perturb(1.0, 0.0), Result::Ok);
  EXPECT_NEAR(phase_distance(g.phase(), phi + 1.0), 0.0, 1e-12);
  EXPECT_EQ(g.perturb(std::numeric_limits<double>::quiet_NaN(), 0.0), Result::NonFiniteInput);
}

TEST(Generator, CapacityIsEnforced) {
  PatternGenerator g(GeneratorCapacity{2, 6, 3}, 1e-3);
  EXPECT_EQ(g.step(), Result::NotLoaded);
  EXPECT_EQ(g.reset(), Result::NotLoaded);
  EXPECT_EQ(g.load(nullptr), Result::InvalidArgument);
  const Ptr fits = pcpg_test::random_pattern(2, 3, 1);
  ASSERT_EQ(g.load(fits), Result::Ok);
  const Ptr too_many_channels = pcpg_test::random_pattern(3, 1, 2);
  EXPECT_EQ(g.load(too_many_channels), Result::CapacityExceeded);
  const Ptr too_high_harmonic = pcpg_test::random_pattern(1, 4, 3);  // harmonic 4 > 3
  EXPECT_EQ(g.load(too_high_harmonic), Result::CapacityExceeded);
  const Ptr seven = std::make_shared<const pcpg::Pattern>(
      3.0, std::vector<pcpg::Channel>{{"a", 0.0, {{1, 1, 0}, {2, 1, 0}, {3, 1, 0}, {1, 1, 1}}},
                                      {"b", 0.0, {{1, 1, 0}, {2, 1, 0}, {3, 1, 0}}}});
  EXPECT_EQ(g.load(seven), Result::CapacityExceeded);  // 7 components > 6
  // A refused load leaves the loaded pattern playing.
  EXPECT_EQ(g.pattern(), fits);
  EXPECT_EQ(g.step(), Result::Ok);
  EXPECT_EQ(g.channels(), 2);
  // A smaller pattern fits, and so does the first again.
  ASSERT_EQ(g.load(pcpg_test::random_pattern(1, 2, 9)), Result::Ok);
  EXPECT_EQ(g.channels(), 1);
  EXPECT_EQ(g.position().size(), 1);
  ASSERT_EQ(g.load(fits), Result::Ok);
  EXPECT_EQ(g.channels(), 2);
  for (int c = 0; c < 2; ++c) EXPECT_NEAR(g.position()[c], fits->evaluate(c, 0.0), 1e-14);
}

TEST(Generator, CommandsAndConstructionValidate) {
  const Ptr p = pcpg_test::random_pattern(2, 2, 1);
  PatternGenerator g(p, 1e-3);
  const double nan = std::numeric_limits<double>::quiet_NaN();
  EXPECT_EQ(g.set_frequency_scale(nan), Result::NonFiniteInput);
  EXPECT_EQ(g.set_frequency_scale(-0.1), Result::InvalidArgument);
  EXPECT_EQ(g.set_amplitude_scale(-1.0), Result::InvalidArgument);
  EXPECT_EQ(g.set_amplitude_scale(1e308), Result::InvalidArgument);  // outputs would overflow
  EXPECT_EQ(g.set_amplitude_scale(0, PatternGenerator::kMaxAmplitudeScale * 2), Result::InvalidArgument);
  EXPECT_EQ(g.set_offset(0, -1e300), Result::InvalidArgument);
  EXPECT_EQ(g.set_amplitude_scale(PatternGenerator::kMaxAmplitudeScale), Result::Ok);
  EXPECT_EQ(g.set_amplitude_scale(2, 1.0), Result::InvalidArgument);
  EXPECT_EQ(g.set_amplitude_scale(-1, 1.0), Result::InvalidArgument);
  EXPECT_EQ(g.set_offset(5, 0.0), Result::InvalidArgument);
  EXPECT_EQ(g.set_offset(0, nan), Result::NonFiniteInput);
  EXPECT_EQ(g.reset(nan), Result::NonFiniteInput);
  EXPECT_EQ(g.reset(0.0, -1.0), Result::InvalidArgument);
  EXPECT_THROW(PatternGenerator(p, 0.0), std::invalid_argument);
  EXPECT_THROW(PatternGenerator(p, nan), std::invalid_argument);
  EXPECT_THROW(PatternGenerator(Ptr{}, 1e-3), std::invalid_argument);
  EXPECT_THROW(PatternGenerator(GeneratorCapacity{0, 1, 1}, 1e-3), std::invalid_argument);
  EXPECT_THROW(PatternGenerator(GeneratorCapacity{1, 1, -1}, 1e-3), std::invalid_argument);
  EXPECT_THROW(PatternGenerator(GeneratorCapacity{1, 1, std::numeric_limits<int>::max()}, 1e-3),
               std::invalid_argument);
  pcpg::GeneratorOptions bad;
  bad.gamma = 0.0;
  EXPECT_THROW(PatternGenerator(p, 1e-3, bad), std::invalid_argument);
}

TEST(Generator, ResetRestoresNeutralCommands) {
  const Ptr p = pcpg_test::random_pattern(2, 3, 6);
  PatternGenerator g(p, 1e-3);
  g.set_frequency_scale(3.0);
  g.set_amplitude_scale(0.1);
  g.set_offset(0, 1.0);
  for (int k = 0; k < 3000; ++k) g.step();
  ASSERT_EQ(g.reset(1.0), Result::Ok);
  EXPECT_EQ(g.time(), 0.0);
  EXPECT_DOUBLE_EQ(g.phase(), 1.0);
  EXPECT_DOUBLE_EQ(g.frequency(), p->fundamental());
  for (int c = 0; c < 2; ++c) EXPECT_NEAR(g.position()[c], p->evaluate(c, 1.0), 1e-14);
}

TEST(Generator, RefusesPatternsAndSpeedsThatWouldAlias) {
  using pcpg::Channel;
  using pcpg::Component;
  const auto make = [](double w0, int k) {
    return std::make_shared<const pcpg::Pattern>(w0, std::vector<Channel>{Channel{"a", 0.0, {Component{k, 1.0, 0.0}}}});
  };
  // fundamental 1e308 and harmonic 100000 at 1 ms: the highest harmonic turns far more than 1 rad per step
  EXPECT_THROW(PatternGenerator(make(1e308, 1), 1e-3), std::invalid_argument);
  EXPECT_THROW(PatternGenerator(make(1.0, 100000), 1e-3), std::invalid_argument);
  EXPECT_NO_THROW(PatternGenerator(make(1.0, 1000), 1e-3));  // exactly 1 rad per step
  // load() into a large capacity refuses the same pattern, leaving the loaded one in place
  PatternGenerator g(GeneratorCapacity{1, 1, 100000}, 1e-3);
  const auto slow = make(10.0, 3);
  ASSERT_EQ(g.load(slow), Result::Ok);
  EXPECT_EQ(g.load(make(1.0, 100000)), Result::InvalidArgument);
  EXPECT_EQ(g.pattern(), slow);
  // the frequency scale may not push the highest harmonic past the bound either: 30 rad/s * s * 1 ms <= 1
  EXPECT_EQ(g.set_frequency_scale(33.0), Result::Ok);
  EXPECT_EQ(g.set_frequency_scale(34.0), Result::InvalidArgument);
  EXPECT_EQ(g.set_frequency_scale(1e300), Result::InvalidArgument);
}

}  // namespace
