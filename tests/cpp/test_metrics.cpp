// The measures of pcpg/metrics.hpp on hand-built inputs. estimate_period, and learn_rsl's use of
// it: the fundamental of a missing-fundamental signal, a rhythm in two of many channels, a
// recording too short for its rhythm, and the reasons given when there is none. cycle_error: a
// known shift, a known amplitude error, a constant channel, weights, bad input. splice_loop: whole
// periods, the most that fit, a much better seam, no window.
#include <gtest/gtest.h>

#include <cmath>
#include <random>
#include <string>
#include <vector>

#include "pcpg/math.hpp"
#include "pcpg/metrics.hpp"
#include "pcpg/pattern.hpp"
#include "pcpg/rsl.hpp"
#include "test_signals.hpp"

namespace {

using pcpg::kTwoPi;

using pcpg_test::make;
using pcpg_test::Signal;

TEST(EstimatePeriod, MissingFundamentalGivesTheTruePeriod) {
  const double w = kTwoPi * 0.8;
  const Signal s = make(30.0, 50.0, 1, [&](double t, int) { return std::sin(2 * w * t) + std::sin(3 * w * t + 0.4); });
  const pcpg::PeriodEstimate e = pcpg::estimate_period(s.view());
  ASSERT_TRUE(e.found) << e.reason;
  EXPECT_NEAR(e.period, 1.0 / 0.8, 0.01);
  EXPECT_GT(e.strength, 0.9);
  EXPECT_GT(e.share, 0.9);
  EXPECT_NEAR(e.cycles, 30.0 * 0.8, 0.5);
}

TEST(RepeatError, ZeroAtThePeriodTwoHalfAPeriodLaterAndChannelsOfWeightZeroSkipped) {
  // 1 Hz sine at 50 Hz in channel 0; channel 1 of weight 0 holds anything, even a NaN.
  const int n = 500, C = 2;
  std::vector<double> x(static_cast<size_t>(n * C));
  for (int t = 0; t < n; ++t) {
    x[static_cast<size_t>(t * C)] = std::sin(kTwoPi * t / 50.0);
    x[static_cast<size_t>(t * C + 1)] = t == 7 ? std::nan("") : 0.01 * t;
  }
  const double weight[] = {1.0, 0.0}, variance[] = {0.5, 1.0};
  const std::vector<double> at_period = pcpg::repeat_error(x.data(), n, C, 50, weight, variance);
  ASSERT_EQ(at_period.size(), static_cast<size_t>(n - 50));
  for (double e : at_period) EXPECT_NEAR(e, 0.0, 1e-12);
  double mean = 0.0;
  for (double e : pcpg::repeat_error(x.data(), n, C, 25, weight, variance)) mean += e / (n - 25);
  EXPECT_NEAR(mean, 2.0, 1e-9);  // x(t + T/2) = -x(t): 4 x^2 / (2 var), var of a unit sine 1/2
  EXPECT_TRUE(pcpg::repeat_error(x.data(), n, C, 0, weight, variance).empty());
  EXPECT_TRUE(pcpg::repeat_error(x.data(), n, C, n, weight, variance).empty());
  const double none[] = {0.0, 0.0};
  EXPECT_TRUE(pcpg::repeat_error(x.data(), n, C, 10, none, variance).empty());
}

TEST(EstimatePeriod, ChannelsWithoutTheRhythmDoNotVetoIt) {
  std::mt19937 rng(3);
  std::normal_distribution<double> noise(0.0, 1.0);
  std::vector<double> walk(8, 0.0);
  // Channels 0 and 1 carry a 1.2 Hz wave; 2..7 wander as random walks with more variance.
  const Signal s = make(10.0, 30.0, 8, [&](double t, int c) {
    if (c < 2) return 0.3 * std::sin(kTwoPi * 1.2 * t + c);
    walk[static_cast<size_t>(c)] += 0.08 * noise(rng);
    return walk[static_cast<size_t>(c)];
  });
  const pcpg::PeriodEstimate e = pcpg::estimate_period(s.view());
  ASSERT_TRUE(e.found) << e.reason;
  EXPECT_NEAR(e.period, 1.0 / 1.2, 0.02);
  for (int c = 2; c < 8; ++c) EXPECT_LT(e.channel_weight[static_cast<size_t>(c)], 0.25) << c;
  EXPECT_GT(std::max(e.channel_weight[0], e.channel_weight[1]), 0.99);
  // The carriers are the channels of weight >= 0.25, strongest first.
  ASSERT_FALSE(e.carriers.empty());
  EXPECT_LT(e.carriers.front(), 2);
  for (size_t i = 0; i < e.carriers.size(); ++i) {
    EXPECT_GE(e.channel_weight[static_cast<size_t>(e.carriers[i])], 0.25);
    if (i > 0) {
      EXPECT_GE(e.channel_weight[static_cast<size_t>(e.carriers[i - 1])],
                e.channel_weight[static_cast<size_t>(e.carriers[i])]);
    }
  }
}

TEST(EstimatePeriod, ConstantAndNoiseAreNotRhythms) {
  const Signal constant = make(10.0, 30.0, 2, [](double, int) { return 0.5; });
  EXPECT_FALSE(pcpg::estimate_period(constant.view()).found);
  std::mt19937 rng(1);
  std::normal_distribution<double> noise(0.0, 1.0);
  const Signal white = make(20.0, 30.0, 1, [&](double, int) { return noise(rng); });
  const pcpg::PeriodEstimate e = pcpg::estimate_period(white.view());
  EXPECT_TRUE(!e.found || e.strength < 0.25);
  const Signal ramp = make(20.0, 30.0, 1, [](double t, int) { return 0.1 * t; });
  EXPECT_FALSE(pcpg::estimate_period(ramp.view()).found);
}

TEST(EstimatePeriod, InvalidOptionsSayWhy) {
  const Signal s = make(5.0, 30.0, 1, [](double t, int) { return std::sin(t); });
  pcpg::PeriodOptions o;
  o.band_high = o.band_low / 2;
  const pcpg::PeriodEstimate e = pcpg::estimate_period(s.view(), o);
  EXPECT_FALSE(e.found);
  EXPECT_NE(e.reason.find("band_low"), std::string::npos) << e.reason;
}

// ---- cycle_error ---------------------------------------------------------------------------

pcpg::Pattern two_joints(double amplitude0 = 1.0, double amplitude1 = 0.4) {
  std::vector<pcpg::Channel> ch(2);
  ch[0] = {"a", 0.3, {{1, amplitude0, 0.2}, {2, 0.25 * amplitude0, -1.0}}};
  ch[1] = {"b", -0.5, {{1, amplitude1, 1.3}, {6, 0.2 * amplitude1, 0.4}}};
  return pcpg::Pattern(kTwoPi, ch);
}

/// The pattern's channels at 2 pi (i + 0.5) / bins + shift, one column each.
Eigen::MatrixXd cycle_of(const pcpg::Pattern& p, const std::vector<int>& channels, int bins, double shift) {
  Eigen::MatrixXd out(bins, static_cast<Eigen::Index>(channels.size()));
  for (int i = 0; i < bins; ++i)
    for (size_t k = 0; k < channels.size(); ++k)
      out(i, static_cast<Eigen::Index>(k)) = p.evaluate(channels[k], kTwoPi * (i + 0.5) / bins + shift);
  return out;
}

TEST(CycleError, FindsAShiftBetweenTheGridPointsExactly) {
  // A sixth harmonic: a shift quantised to the grid of 4 bins shifts alone would cost up to
  // 6 pi / 512 of it (3.7 %); the refinement finds the shift itself.
  const pcpg::Pattern p = two_joints();
  const double delta = 2.0 + 0.37 * kTwoPi / (4 * 128);
  const Eigen::MatrixXd ref = cycle_of(p, {0, 1}, 128, delta);
  pcpg::CycleFit fit;
  ASSERT_TRUE(pcpg::ok(pcpg::cycle_error(p, ref, {0, 1}, {}, &fit)));
  EXPECT_LT(fit.error, 1e-6);
  EXPECT_NEAR(fit.shift, delta, 1e-6);
  ASSERT_EQ(fit.channel_error.size(), 2u);
  EXPECT_LT(fit.channel_error[1], 1e-6);
  // the columns in another order, one channel alone
  ASSERT_TRUE(pcpg::ok(pcpg::cycle_error(p, cycle_of(p, {1}, 64, -1.0), {1}, {}, &fit)));
  EXPECT_LT(fit.error, 1e-6);
  EXPECT_NEAR(fit.shift, -1.0, 1e-6);
}

TEST(CycleError, AnAmplitudeErrorIsItsShareOfTheReference) {
  // pattern A sin, reference B sin: best shift 0, RMS difference |A - B| / sqrt 2, reference
  // deviation B / sqrt 2.
  std::vector<pcpg::Channel> ch{{"a", 0.1, {{1, 1.0, 0.0}}}};
  const pcpg::Pattern p(kTwoPi, ch);
  std::vector<pcpg::Channel> bigger{{"a", 0.1, {{1, 1.25, 0.0}}}};
  const Eigen::MatrixXd ref = cycle_of(pcpg::Pattern(kTwoPi, bigger), {0}, 100, 0.0);
  pcpg::CycleFit fit;
  ASSERT_TRUE(pcpg::ok(pcpg::cycle_error(p, ref, {0}, {}, &fit)));
  EXPECT_NEAR(fit.error, 0.25 / 1.25, 1e-9);
  EXPECT_NEAR(fit.channel_error[0], 0.25 / 1.25, 1e-9);
  EXPECT_NEAR(fit.shift, 0.0, 1e-6);
  // an offset error counts the same way: 0.2 off a deviation of 1 / sqrt 2
  const Eigen::MatrixXd lifted = cycle_of(p, {0}, 100, 0.0).array() + 0.2;
  ASSERT_TRUE(pcpg::ok(pcpg::cycle_error(p, lifted, {0}, {}, &fit)));
  EXPECT_NEAR(fit.error, 0.2 * std::sqrt(2.0), 1e-9);
}

TEST(CycleError, WeightsAndTheDefaultOfTheReferencesVariance) {
  // Both channels 20 % and 50 % too small in the pattern: e_0 = 0.2, e_1 = 0.5 at shift 0.
  const pcpg::Pattern p = two_joints(0.8, 0.2);
  const Eigen::MatrixXd ref = cycle_of(two_joints(1.0, 0.4), {0, 1}, 128, 0.0);
  pcpg::CycleFit fit;
  ASSERT_TRUE(pcpg::ok(pcpg::cycle_error(p, ref, {0, 1}, {3.0, 1.0}, &fit)));
  EXPECT_NEAR(fit.channel_error[0], 0.2, 1e-9);
  EXPECT_NEAR(fit.channel_error[1], 0.5, 1e-9);
  EXPECT_NEAR(fit.error, std::sqrt((3.0 * 0.04 + 1.0 * 0.25) / 4.0), 1e-9);
  // default: each channel by its variance, sqrt(sum err2 / sum var)
  double var[2], err2[2];
  for (int k = 0; k < 2; ++k) {
    const Eigen::VectorXd d = ref.col(k) - cycle_of(p, {k}, 128, 0.0).col(0);
    var[k] = (ref.col(k).array() - ref.col(k).mean()).square().mean();
    err2[k] = d.squaredNorm() / 128;
  }
  ASSERT_TRUE(pcpg::ok(pcpg::cycle_error(p, ref, {0, 1}, {}, &fit)));
  EXPECT_NEAR(fit.error, std::sqrt((err2[0] + err2[1]) / (var[0] + var[1])), 1e-9);
  // weight 0 leaves a channel out
  ASSERT_TRUE(pcpg::ok(pcpg::cycle_error(p, ref, {0, 1}, {0.0, 2.0}, &fit)));
  EXPECT_NEAR(fit.error, 0.5, 1e-9);
  EXPECT_EQ(fit.channel_error[0], 0.0);
}

TEST(CycleError, AConstantReferenceChannelIsLeftOut) {
  const pcpg::Pattern p = two_joints();
  Eigen::MatrixXd ref = cycle_of(p, {0, 1}, 64, 0.5);
  ref.col(1).setConstant(12.0);  // the pattern's channel moves; the reference does not
  pcpg::CycleFit fit;
  ASSERT_TRUE(pcpg::ok(pcpg::cycle_error(p, ref, {0, 1}, {1.0, 1.0}, &fit)));
  EXPECT_LT(fit.error, 1e-6);
  EXPECT_EQ(fit.channel_error[1], 0.0);
  ref.col(0).setConstant(-3.0);
  ASSERT_TRUE(pcpg::ok(pcpg::cycle_error(p, ref, {0, 1}, {}, &fit)));
  EXPECT_EQ(fit.error, 0.0);  // nothing moves: nothing to judge
}

TEST(CycleError, BadInputSaysWhat) {
  const pcpg::Pattern p = two_joints();
  const Eigen::MatrixXd ref = cycle_of(p, {0, 1}, 16, 0.0);
  pcpg::CycleFit fit;
  std::string why;
  EXPECT_EQ(pcpg::cycle_error(p, ref.topRows(3), {0, 1}, {}, &fit, &why), pcpg::Result::InvalidArgument);
  EXPECT_NE(why.find("4 bins"), std::string::npos) << why;
  EXPECT_EQ(pcpg::cycle_error(p, ref, {0, 2}, {}, &fit, &why), pcpg::Result::InvalidArgument);
  EXPECT_NE(why.find("channel 2"), std::string::npos) << why;
  EXPECT_EQ(pcpg::cycle_error(p, ref, {0}, {}, &fit, &why), pcpg::Result::InvalidArgument);
  EXPECT_NE(why.find("columns"), std::string::npos) << why;
  EXPECT_EQ(pcpg::cycle_error(p, ref, {0, 1}, {1.0}, &fit, &why), pcpg::Result::InvalidArgument);
  EXPECT_NE(why.find("one weight per channel"), std::string::npos) << why;
  EXPECT_EQ(pcpg::cycle_error(p, ref, {0, 1}, {1.0, -1.0}, &fit, &why), pcpg::Result::InvalidArgument);
  Eigen::MatrixXd bad = ref;
  bad(3, 1) = std::nan("");
  EXPECT_EQ(pcpg::cycle_error(p, bad, {0, 1}, {}, &fit, &why), pcpg::Result::InvalidArgument);
  EXPECT_NE(why.find("non-finite"), std::string::npos) << why;
}

// ---- splice_loop ----------------------------------------------------------------------------

TEST(SpliceLoop, LoopsAWholeNumberOfPeriods) {
  const double T = 0.8;
  const Signal s = make(4.3 * T, 100.0, 2, [&](double t, int c) {
    return std::sin(kTwoPi * t / T + c) + 0.3 * std::sin(2 * kTwoPi * t / T);
  });
  const pcpg::Normalization norm = pcpg::compute_normalization(s.view());
  const pcpg::LoopWindow loop = pcpg::splice_loop(s.view(), norm, T * 1.01, 100.0);  // estimate 1 % off
  ASSERT_TRUE(loop.found);
  const double start = loop.start, length = loop.length;
  const double periods = length / T;
  EXPECT_NEAR(periods, std::round(periods), 0.01 * std::round(periods));
  EXPECT_GE(std::round(periods), 3.0);
  EXPECT_GE(start, 0.0);
  EXPECT_LE(start + length, s.view().duration() + 1e-9);
}

TEST(SpliceLoop, HoldsTheMostWholePeriodsThatFit) {
  // 4.1 periods (124 samples) with the estimate 0.5 % long: four periods fit (4.08 of the estimate), and the
  // loop may hold them, which the count with the whole splice range (3 %) did not allow. On a
  // clean signal every seam is near zero and the grid's quantisation of the length decides
  // between three and four periods; a strong preference for the longer loop shows that four
  // are a candidate, and at the default power a seam clearly better decides (next test).
  const double T = 1.0;
  const Signal s = make(4.134 * T, 30.0, 2, [&](double t, int c) {
    return std::sin(kTwoPi * t / T + c) + 0.4 * std::sin(2 * kTwoPi * t / T + 1.0);
  });
  const pcpg::Normalization norm = pcpg::compute_normalization(s.view());
  pcpg::SpliceOptions options;
  options.coverage_power = 40.0;
  const pcpg::LoopWindow loop = pcpg::splice_loop(s.view(), norm, T * 1.005, 30.0, options);
  ASSERT_TRUE(loop.found);
  const double start = loop.start, length = loop.length;
  EXPECT_NEAR(length / T, 4.0, 0.04);
  EXPECT_GE(start, 0.0);
  EXPECT_LE(start + length, s.view().duration() + 1e-9);
}

TEST(SpliceLoop, OneFewerPeriodOnlyForAMuchBetterSeam) {
  // 3.5 periods whose level jumps by 0.3 after the first period: a loop of three periods
  // (0 .. 3 T) carries the jump into its seam, one of two periods after the jump has none and
  // wins; on the clean signal every seam is as good and the loop keeps three periods.
  const double T = 1.0;
  const auto wave = [&](double t, int) { return std::sin(kTwoPi * t / T) + 0.3 * std::sin(3 * kTwoPi * t / T); };
  const Signal clean = make(3.5 * T, 50.0, 1, wave);
  const Signal stepped = make(3.5 * T, 50.0, 1, [&](double t, int c) { return wave(t, c) + (t > 1.2 * T ? 0.3 : 0.0); });
  const pcpg::LoopWindow a = pcpg::splice_loop(clean.view(), pcpg::compute_normalization(clean.view()), T, 50.0);
  EXPECT_NEAR(a.length / T, 3.0, 0.03);
  const pcpg::LoopWindow b = pcpg::splice_loop(stepped.view(), pcpg::compute_normalization(stepped.view()), T, 50.0);
  EXPECT_NEAR(b.length / T, 2.0, 0.02);
  EXPECT_GE(b.start, 1.2 * T - 0.05);
}


TEST(SpliceLoop, NoWindowForBadInputOrTooFewPeriods) {
  const double T = 1.0;
  const Signal s = make(1.6 * T, 50.0, 1, [&](double t, int) { return std::sin(kTwoPi * t / T); });
  const pcpg::Normalization norm = pcpg::compute_normalization(s.view());
  const pcpg::LoopWindow short_one = pcpg::splice_loop(s.view(), norm, T, 50.0);
  EXPECT_FALSE(short_one.found);  // fewer than two periods: the periods that fit, from the start
  EXPECT_EQ(short_one.start, 0.0);
  EXPECT_NEAR(short_one.length, T, 1e-12);
  EXPECT_FALSE(pcpg::splice_loop(s.view(), norm, 0.0, 50.0).found);
  EXPECT_FALSE(pcpg::splice_loop(s.view(), norm, T, std::nan("")).found);
  pcpg::Normalization wrong = norm;
  wrong.scale.resize(2);
  EXPECT_FALSE(pcpg::splice_loop(s.view(), wrong, T, 50.0).found);
}

TEST(LearnRsl, TooShortNamesTheRhythmAndHowOftenItRepeats) {
  const Signal s = make(1.6, 50.0, 1, [](double t, int) { return std::sin(kTwoPi * 1.0 * t); });
  pcpg::RslResult result;
  std::string message;
  const pcpg::Result r = pcpg::learn_rsl(s.view(), {"joint"}, pcpg::RslOptions{}, &result, {}, &message);
  EXPECT_EQ(r, pcpg::Result::TooShort);
  EXPECT_NE(message.find("holds only 1."), std::string::npos) << message;
  EXPECT_NE(message.find("carried by joint"), std::string::npos) << message;
}

TEST(LearnRsl, StartsFromTheEstimateAndKeepsTheRhythmOfTwoOfSixChannels) {
  std::mt19937 rng(5);
  std::normal_distribution<double> noise(0.0, 1.0);
  std::vector<double> walk(6, 0.0);
  const double f = 0.9;
  const Signal s = make(15.0, 30.0, 6, [&](double t, int c) {
    if (c == 1) return 0.5 * std::sin(kTwoPi * f * t) + 0.2 * std::sin(2 * kTwoPi * f * t + 1.0);
    if (c == 4) return 0.3 * std::cos(kTwoPi * f * t);
    walk[static_cast<size_t>(c)] += 0.05 * noise(rng);
    return walk[static_cast<size_t>(c)];
  });
  pcpg::RslResult result;
  std::string message;
  const std::vector<std::string> names = {"a", "b", "c", "d", "e", "f"};
  const pcpg::Result r = pcpg::learn_rsl(s.view(), names, pcpg::RslOptions{}, &result, {}, &message);
  ASSERT_EQ(r, pcpg::Result::Ok) << message;
  EXPECT_NEAR(result.estimate.period, 1.0 / f, 0.03);
  ASSERT_FALSE(result.rounds.empty());
  const auto& first = result.rounds.front().start_frequencies[1];
  ASSERT_FALSE(first.empty());
  EXPECT_NEAR(first.front(), kTwoPi / result.estimate.period, 1e-9);
  EXPECT_NEAR(result.pattern->fundamental() / (kTwoPi * f), 1.0, 0.01);
}

}  // namespace
