// Pattern: validation with messages naming the field, evaluation, and make_pattern.
#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <stdexcept>
#include <string>

#include "pcpg/learner.hpp"
#include "pcpg/math.hpp"
#include "pcpg/pattern.hpp"

namespace {

using pcpg::Channel;
using pcpg::Pattern;
using pcpg::Result;

std::vector<Channel> two_channels() {
  return {{"LShoulderPitch", 0.7, {{1, 0.3, -0.4}, {3, 0.1, 1.0}}}, {"RShoulderPitch", -0.2, {{2, 0.05, 0.0}}}};
}

/// Expects both the constructor and check() to reject the channels, naming `field`.
void expect_rejected(double fundamental, const std::vector<Channel>& channels, const std::string& field) {
  std::string message;
  EXPECT_EQ(Pattern::check(fundamental, channels, &message), Result::InvalidArgument);
  EXPECT_NE(message.find(field), std::string::npos) << "message '" << message << "' should name " << field;
  try {
    Pattern p(fundamental, channels);
    ADD_FAILURE() << "constructor accepted an invalid pattern (" << field << ")";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find(field), std::string::npos) << e.what();
  }
}

TEST(Pattern, AcceptsAValidPattern) {
  std::string message;
  EXPECT_EQ(Pattern::check(6.0, two_channels(), &message), Result::Ok);
  const Pattern p(6.0, two_channels(), "{\"source\": \"unit test\"}");
  EXPECT_EQ(p.channels(), 2);
  EXPECT_DOUBLE_EQ(p.fundamental(), 6.0);
  EXPECT_DOUBLE_EQ(p.period(), 2.0 * pcpg::kPi / 6.0);
  EXPECT_EQ(p.max_harmonic(), 3);
  EXPECT_EQ(p.total_components(), 3);
  EXPECT_EQ(p.max_components(), 2);
  EXPECT_EQ(p.channel_index("RShoulderPitch"), 1);
  EXPECT_EQ(p.channel_index("nope"), -1);
  EXPECT_EQ(p.provenance(), "{\"source\": \"unit test\"}");
  EXPECT_THROW(p.channel(2), std::out_of_range);
}

TEST(Pattern, RejectsInvalidFieldsNamingThem) {
  const double nan = std::numeric_limits<double>::quiet_NaN();
  const double inf = std::numeric_limits<double>::infinity();
  expect_rejected(0.0, two_channels(), "fundamental");
  expect_rejected(-1.0, two_channels(), "fundamental");
  expect_rejected(nan, two_channels(), "fundamental");
  expect_rejected(inf, two_channels(), "fundamental");
  expect_rejected(6.0, {}, "channel");

  auto c = two_channels();
  c[1].name = "";
  expect_rejected(6.0, c, "channels[1].name");
  c = two_channels();
  c[1].name = c[0].name;
  expect_rejected(6.0, c, "channels[1].name");
  c = two_channels();
  c[0].offset = nan;
  expect_rejected(6.0, c, "channels[0].offset");
  c = two_channels();
  c[0].components[1].harmonic = 0;
  expect_rejected(6.0, c, "channels[0].components[1].harmonic");
  c = two_channels();
  c[0].components[1].harmonic = -3;
  expect_rejected(6.0, c, "channels[0].components[1].harmonic");
  c = two_channels();
  c[0].components[1].harmonic = Pattern::kMaxHarmonic + 1;
  expect_rejected(6.0, c, "channels[0].components[1].harmonic");
  c = two_channels();
  c[0].components[1].harmonic = std::numeric_limits<int>::max();
  expect_rejected(6.0, c, "channels[0].components[1].harmonic");
  c = two_channels();
  c[0].components[1].harmonic = Pattern::kMaxHarmonic;
  EXPECT_EQ(Pattern::check(6.0, c, nullptr), Result::Ok);
  c = two_channels();
  c[1].components[0].amplitude = -0.1;
  expect_rejected(6.0, c, "channels[1].components[0].amplitude");
  c = two_channels();
  c[1].components[0].amplitude = inf;
  expect_rejected(6.0, c, "channels[1].components[0].amplitude");
  c = two_channels();
  c[0].components[0].phase = nan;
  expect_rejected(6.0, c, "channels[0].components[0].phase");
}

TEST(Pattern, ChannelsWithoutComponentsAreConstant) {
  const Pattern p(3.0, {{"still", 0.25, {}}});
  EXPECT_EQ(p.max_harmonic(), 0);
  EXPECT_DOUBLE_EQ(p.evaluate(0, 1.234), 0.25);
}

TEST(Pattern, PhasesAreWrappedIntoMinusPiPi) {
  const Pattern p(2.0, {{"a", 0.0, {{1, 1.0, 7.0}, {2, 1.0, -4.0}, {3, 1.0, pcpg::kPi}, {4, 1.0, -pcpg::kPi}}}});
  for (const auto& k : p.channel(0).components) {
    EXPECT_GT(k.phase, -pcpg::kPi);
    EXPECT_LE(k.phase, pcpg::kPi);
  }
  EXPECT_NEAR(p.channel(0).components[0].phase, 7.0 - 2.0 * pcpg::kPi, 1e-15);
  EXPECT_DOUBLE_EQ(p.channel(0).components[2].phase, pcpg::kPi);
  EXPECT_DOUBLE_EQ(p.channel(0).components[3].phase, pcpg::kPi);
}

TEST(Pattern, EvaluateIsTheFourierSeries) {
  const Pattern p(6.0, two_channels());
  for (double phi : {0.0, 0.3, 2.0, -1.0, 10.0}) {
    const double q0 = 0.7 + 0.3 * std::sin(phi - 0.4) + 0.1 * std::sin(3 * phi + 1.0);
    const double q1 = -0.2 + 0.05 * std::sin(2 * phi);
    EXPECT_NEAR(p.evaluate(0, phi), q0, 1e-15);
    EXPECT_NEAR(p.evaluate(1, phi), q1, 1e-15);
  }
}

TEST(Pattern, MakePatternEqualsTheLearnerOutputAtThisInstant) {
  // A learner with a known state: reference at w0, a second oscillator at 2 w0 and a third at
  // 2 w0 + a little (summed into harmonic 2), a fourth far below the fundamental (dropped).
  pcpg::Learner l({3, 2});
  Eigen::VectorXd x(5), y(5), w(5), a(5), p(5), c(2);
  x << 0.6, -0.8, 0.3, 1.0, 0.2;
  y << -0.8, 0.6, 0.95, 0.0, 0.98;
  w << 5.0, 10.0, 10.2, 15.0, 1.0;
  a << 0.4, 0.2, 0.1, -0.3, 0.5;
  p.setZero();
  c << 0.05, -0.1;
  ASSERT_EQ(l.set_state(x, y, w, a, p, c), Result::Ok);
  Eigen::VectorXd mean(2), scale(2);
  mean << 1.0, -0.5;
  scale << 0.5, 2.0;
  ASSERT_EQ(l.set_normalization(mean, scale), Result::Ok);
  const Pattern pat = pcpg::make_pattern(l, {"a", "b"});
  EXPECT_DOUBLE_EQ(pat.fundamental(), 5.0);
  const double th0 = l.oscillator_phase(0);
  EXPECT_NEAR(pat.evaluate(0, th0), l.output()[0], 1e-12);
  // Channel 1 lost the oscillator at 0.2 w0: its output minus that oscillator's share.
  EXPECT_NEAR(pat.evaluate(1, th0), l.output()[1] - scale[1] * a[4] * x[4], 1e-12);
  EXPECT_EQ(pat.channel(0).components.size(), 2u);  // harmonics 1 and 2
  EXPECT_EQ(pat.channel(1).components.size(), 1u);  // harmonic 3
  EXPECT_EQ(pat.channel(1).components[0].harmonic, 3);
  EXPECT_THROW(pcpg::make_pattern(l, {"a"}), std::invalid_argument);
  // min_amplitude drops the small ones (raw units).
  const Pattern big = pcpg::make_pattern(l, {"a", "b"}, "{}", 0.25);
  EXPECT_EQ(big.channel(0).components.size(), 0u);
}

TEST(Pattern, MakePatternReadsAnOscillatorTurningBackwardsAtItsSpeed) {
  // The reference at -w0 and a second oscillator at -2 w0 turn backwards: the same motion as
  // forward oscillators at w0 and 2 w0 with mirrored phases. The pattern must equal the output
  // now and, played forward at w0, a moment later.
  pcpg::Learner l({2});
  Eigen::VectorXd x(2), y(2), w(2), a(2), p(2), c(1);
  x << 0.6, -0.8;
  y << -0.8, 0.6;
  w << -5.0, -10.0;
  a << 0.4, 0.2;
  p.setZero();
  c << 0.05;
  ASSERT_EQ(l.set_state(x, y, w, a, p, c), Result::Ok);
  const Pattern pat = pcpg::make_pattern(l, {"a"});
  EXPECT_DOUBLE_EQ(pat.fundamental(), 5.0);
  ASSERT_EQ(pat.channel(0).components.size(), 2u);
  EXPECT_EQ(pat.channel(0).components[1].harmonic, 2);
  const double th0 = pcpg::kPi - l.oscillator_phase(0);
  EXPECT_NEAR(pat.evaluate(0, th0), l.output()[0], 1e-12);
  // A free-running (unforced, on its limit cycle) oscillator at -w turns to theta - w dt.
  for (double dt : {0.01, 0.1, 0.4}) {
    double expected = c[0];
    for (int i = 0; i < 2; ++i) {
      const double th = l.oscillator_phase(i) + w[i] * dt;  // w < 0: backwards
      expected += a[i] * std::hypot(x[i], y[i]) * std::sin(th);
    }
    EXPECT_NEAR(pat.evaluate(0, th0 + 5.0 * dt), expected, 1e-12) << dt;
  }
}

}  // namespace
