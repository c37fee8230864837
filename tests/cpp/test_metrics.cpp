// estimate_period (pcpg/metrics.hpp) on hand-built signals, and learn_rsl's use of it: the
// fundamental of a missing-fundamental signal, a rhythm in two of many channels, a recording too
// short for its rhythm, and the reasons given when there is none.
#include <gtest/gtest.h>

#include <cmath>
#include <random>
#include <string>
#include <vector>

#include "pcpg/math.hpp"
#include "pcpg/metrics.hpp"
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
