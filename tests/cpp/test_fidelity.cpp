// cycle_fidelity (pcpg/fidelity.hpp) on generated recordings: a steady one and its exact pattern,
// a drifting tempo that smears the fixed fold (the waveform error's reference) while the cycles
// keep the person's amplitude, a joint lost, overshot or invented, a relative phase lag, the
// bound on the cycles judged, and bad input.
#include <gtest/gtest.h>

#include <cmath>
#include <random>
#include <vector>

#include "pcpg/fidelity.hpp"
#include "pcpg/math.hpp"
#include "pcpg/metrics.hpp"
#include "pcpg/pattern.hpp"
#include "test_signals.hpp"

namespace {

using pcpg::kTwoPi;
using pcpg_test::Signal;

constexpr double kHz = 0.8;
const double kW = kTwoPi * kHz;

/// The person's cycle: two joints that carry the rhythm and one held still at 0.02 rad.
double person(double phi, int c) {
  if (c == 0) return 0.6 * std::sin(phi) + 0.2 * std::sin(2 * phi + 0.5);
  if (c == 1) return 0.4 * std::sin(phi + 1.0) + 0.1 * std::sin(3 * phi);
  return 0.02;
}

/// Its pattern, joint 0's amplitude times a0, joint 1 `late` rad behind, joint 2 moved by a2.
pcpg::Pattern pattern_of(double a0 = 1.0, double late = 0.0, double a2 = 0.0, double w = kW) {
  std::vector<pcpg::Channel> ch{{"a", 0.0, {{1, 0.6 * a0, 0.0}, {2, 0.2 * a0, 0.5}}},
                                {"b", 0.0, {{1, 0.4, 1.0 - late}, {3, 0.1, -3.0 * late}}},
                                {"c", 0.02, {}}};
  if (a2 > 0.0) ch[2].components.push_back({1, a2, 0.0});
  return pcpg::Pattern(w, ch);
}

/// The recording: `duration` s at 100 Hz, the tempo w (1 + drift sin(w t / 12)) from the phase
/// phase0, Gaussian noise of `noise` rad on the moving joints.
Signal recording(double duration, double drift, double noise, double phase0 = 0.0, unsigned seed = 1) {
  std::mt19937 rng(seed);
  std::normal_distribution<double> n01(0.0, 1.0);
  const double nu = kW / 12.0;
  return pcpg_test::make(duration, 100.0, 3, [&](double t, int c) {
    const double phi = phase0 + kW * t + drift * kW / nu * (1.0 - std::cos(nu * t));
    return person(phi, c) + (c < 2 ? noise * n01(rng) : 0.0);
  });
}

pcpg::CycleFidelity judge(const pcpg::Pattern& p, const Signal& s, const pcpg::FidelityOptions& o = {}) {
  pcpg::CycleFidelity f;
  std::string message;
  const pcpg::Result r = pcpg::cycle_fidelity(p, s.view(), o, &f, &message);
  EXPECT_TRUE(pcpg::ok(r)) << message;
  return f;
}

/// The waveform error's reference: the recording's whole periods of T folded and averaged
/// (bins x C), as pcpg.metrics.waveform_error folds it.
Eigen::MatrixXd fold(const Signal& s, double T, int bins) {
  const double last = s.times.back();
  const int cycles = static_cast<int>(std::floor(last / T + 1e-9));
  const double start = last - cycles * T;
  Eigen::MatrixXd ref = Eigen::MatrixXd::Zero(bins, s.channels);
  for (int k = 0; k < cycles; ++k)
    for (int i = 0; i < bins; ++i) {
      const double t = start + (k + (i + 0.5) / bins) * T;
      const size_t j = static_cast<size_t>(std::floor(t * 100.0));
      const double a = t * 100.0 - static_cast<double>(j);
      for (int c = 0; c < s.channels; ++c)
        ref(i, c) += ((1 - a) * s.values[j * 3 + static_cast<size_t>(c)] + a * s.values[(j + 1) * 3 + static_cast<size_t>(c)]) / cycles;
    }
  return ref;
}

/// A pattern of the fold's first five harmonics (what a learner copying the smear makes).
pcpg::Pattern pattern_of_fold(const Eigen::MatrixXd& ref, double w) {
  const int bins = static_cast<int>(ref.rows());
  std::vector<pcpg::Channel> ch;
  for (int c = 0; c < ref.cols(); ++c) {
    pcpg::Channel out{std::string(1, static_cast<char>('a' + c)), ref.col(c).mean(), {}};
    for (int k = 1; k <= 5; ++k) {
      double a = 0.0, b = 0.0;
      for (int i = 0; i < bins; ++i) {
        const double phi = kTwoPi * (i + 0.5) / bins;
        a += 2.0 / bins * ref(i, c) * std::cos(k * phi);
        b += 2.0 / bins * ref(i, c) * std::sin(k * phi);
      }
      if (std::hypot(a, b) > 1e-9) out.components.push_back({k, std::hypot(a, b), std::atan2(a, b)});
    }
    ch.push_back(out);
  }
  return pcpg::Pattern(w, ch);
}

TEST(CycleFidelity, ASteadyRecordingAndItsExactPatternScoreZero) {
  // From the phase 1 rad: the cycles start between the candidate boundaries, at (2 pi - 1) / w.
  const Signal s = recording(60.0, 0.0, 0.0, 1.0);
  const pcpg::CycleFidelity f = judge(pattern_of(), s);
  const double T = 1.0 / kHz;
  EXPECT_EQ(f.cycles, 47);  // 47.99 periods, the first from 1.05 s: the last ends at 59.80 s
  ASSERT_EQ(f.boundaries.size(), 48u);
  for (size_t k = 0; k + 1 < f.boundaries.size(); ++k) EXPECT_NEAR(f.boundaries[k + 1] - f.boundaries[k], T, 1e-3);
  EXPECT_NEAR(f.boundaries.front(), (kTwoPi - 1.0) / kW, 1e-3);
  EXPECT_NEAR(f.period, T, 1e-4);
  EXPECT_LT(f.drift, 0.01);
  EXPECT_LT(f.error, 1e-3);
  EXPECT_LT(f.variation, 1e-3);
  EXPECT_LT(f.ratio, 0.1);  // against the floor (variation_floor), not against 0
  EXPECT_EQ(f.carriers, (std::vector<int>{0, 1}));
  EXPECT_TRUE(f.lost.empty() && f.overshoot.empty() && f.invented.empty());
  EXPECT_TRUE(f.faithful);
  EXPECT_NEAR(f.amplitude_ratio[0], 1.0, 1e-3);
  EXPECT_TRUE(std::isnan(f.amplitude_ratio[2]));  // still
  EXPECT_TRUE(std::isnan(f.channel_error[2]));    // constant: not judged
  EXPECT_NEAR(f.phase_lag[0], 0.0, 0.01);
  EXPECT_GT(f.periodicity[0], 0.99);
  EXPECT_EQ(f.periodicity[2], 0.0);
}

TEST(CycleFidelity, UnderADriftingTempoTheCleanCycleBeatsTheSmearedFold) {
  // +-8 % tempo over 12 cycles: the fixed fold at the mean period averages cycles displaced by
  // up to 0.96 rad, so its cycle is smeared and shrunk.
  const Signal s = recording(60.0, 0.08, 0.01);
  const pcpg::Pattern clean = pattern_of();
  const Eigen::MatrixXd ref = fold(s, 1.0 / kHz, 128);
  const pcpg::Pattern smeared = pattern_of_fold(ref, kW);
  // The waveform error prefers the smear ...
  pcpg::CycleFit fit_clean, fit_smeared;
  ASSERT_TRUE(pcpg::ok(pcpg::cycle_error(clean, ref, {0, 1, 2}, {}, &fit_clean)));
  ASSERT_TRUE(pcpg::ok(pcpg::cycle_error(smeared, ref, {0, 1, 2}, {}, &fit_smeared)));
  EXPECT_LT(fit_smeared.error, 0.05);
  EXPECT_GT(fit_clean.error, 0.3);
  // ... the cycles do not: the clean cycle is at the person's variation floor, the smear far off.
  const pcpg::CycleFidelity good = judge(clean, s), bad = judge(smeared, s);
  EXPECT_GT(good.drift, 0.5);
  EXPECT_GT(good.variation, 0.01);
  EXPECT_LT(good.ratio, 1.2);
  EXPECT_GE(good.ratio, 0.9);
  EXPECT_TRUE(good.faithful);
  EXPECT_GT(bad.error, 5.0 * good.error);
  EXPECT_GT(bad.ratio, 3.0);
  EXPECT_FALSE(bad.faithful);
  EXPECT_LT(bad.amplitude_ratio[0], 0.75);
  EXPECT_EQ(bad.lost, (std::vector<int>{0, 1}));
}

TEST(CycleFidelity, ALostAndAnOvershootingJointAreNamed) {
  const Signal s = recording(30.0, 0.0, 0.0);
  const pcpg::CycleFidelity lost = judge(pattern_of(0.5), s);
  EXPECT_EQ(lost.lost, (std::vector<int>{0}));
  EXPECT_TRUE(lost.overshoot.empty());
  EXPECT_NEAR(lost.amplitude_ratio[0], 0.5, 0.01);
  EXPECT_NEAR(lost.amplitude_ratio[1], 1.0, 0.01);
  // the difference is half the joint's motion: RMS 0.5 sqrt(0.6^2 / 2 + 0.2^2 / 2), in rad
  EXPECT_NEAR(lost.channel_rms[0], 0.5 * std::sqrt(0.2), 2e-3);
  EXPECT_NEAR(lost.channel_error[0], 0.5, 0.01);
  EXPECT_FALSE(lost.faithful);
  const pcpg::CycleFidelity over = judge(pattern_of(1.6), s);
  EXPECT_EQ(over.overshoot, (std::vector<int>{0}));
  EXPECT_TRUE(over.lost.empty());
  EXPECT_FALSE(over.faithful);
}

TEST(CycleFidelity, AStillJointThatThePatternMovesIsInvented) {
  const Signal s = recording(30.0, 0.0, 0.0);
  const pcpg::CycleFidelity f = judge(pattern_of(1.0, 0.0, 0.1), s);
  EXPECT_EQ(f.invented, (std::vector<int>{2}));
  EXPECT_NEAR(f.pattern_amplitude[2], 0.2, 1e-3);
  EXPECT_LT(f.person_amplitude[2], 1e-9);
  EXPECT_TRUE(f.lost.empty() && f.overshoot.empty());
  EXPECT_FALSE(f.faithful);
  // a still joint moved by less than 5 degrees is not invented
  EXPECT_TRUE(judge(pattern_of(1.0, 0.0, 0.03), s).invented.empty());
}

TEST(CycleFidelity, ARelativePhaseLagIsMeasuredWithItsSign) {
  // Joint 1 of the pattern 0.4 rad behind the person's: with one phase origin for all joints the
  // lag stays between them (the larger joint 0 pins the origin).
  const Signal s = recording(30.0, 0.0, 0.0);
  const pcpg::CycleFidelity f = judge(pattern_of(1.0, 0.4), s);
  EXPECT_NEAR(f.phase_lag[1] - f.phase_lag[0], 0.4, 0.03);
  EXPECT_GT(f.phase_lag[1], 0.2);
  EXPECT_TRUE(std::isnan(f.phase_lag[2]));
}

TEST(CycleFidelity, AtMostTheLastMaxCyclesPeriodsAreJudged) {
  const Signal s = recording(60.0, 0.0, 0.0);
  pcpg::FidelityOptions o;
  o.max_cycles = 10;
  const pcpg::CycleFidelity f = judge(pattern_of(), s, o);
  EXPECT_LE(f.cycles, 10);
  EXPECT_GE(f.cycles, 9);
  EXPECT_GE(f.boundaries.front(), s.times.back() - 10.0 / kHz - 1e-9);
}

TEST(CycleFidelity, BadInputIsRefusedWithAMessage) {
  const Signal s = recording(10.0, 0.0, 0.0);
  pcpg::CycleFidelity f;
  std::string message;
  // channels
  const pcpg::Pattern one(kW, {{"a", 0.0, {{1, 0.6, 0.0}}}});
  EXPECT_EQ(pcpg::cycle_fidelity(one, s.view(), {}, &f, &message), pcpg::Result::SizeMismatch);
  EXPECT_NE(message.find("channels"), std::string::npos) << message;
  // shorter than one period of the pattern (period 12.5 s)
  message.clear();
  EXPECT_EQ(pcpg::cycle_fidelity(pattern_of(1.0, 0.0, 0.0, kW / 10.0), s.view(), {}, &f, &message),
            pcpg::Result::TooShort);
  EXPECT_NE(message.find("shorter than one period"), std::string::npos) << message;
  // options
  pcpg::FidelityOptions o;
  o.bins = 3;
  EXPECT_EQ(pcpg::cycle_fidelity(pattern_of(), s.view(), o, &f, &message), pcpg::Result::InvalidArgument);
  o = {};
  o.max_cycle = 0.9;
  EXPECT_EQ(pcpg::cycle_fidelity(pattern_of(), s.view(), o, &f, &message), pcpg::Result::InvalidArgument);
  // nothing moves
  const Signal still = pcpg_test::make(10.0, 100.0, 3, [](double, int) { return 0.1; });
  EXPECT_EQ(pcpg::cycle_fidelity(pattern_of(), still.view(), {}, &f, &message), pcpg::Result::NoRhythm);
  // a NaN sample
  Signal bad = s;
  bad.values[40] = std::nan("");
  EXPECT_EQ(pcpg::cycle_fidelity(pattern_of(), bad.view(), {}, &f, &message), pcpg::Result::NonFiniteInput);
}

}  // namespace
