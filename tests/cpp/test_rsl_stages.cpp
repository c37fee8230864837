// The stages of repeated suggestion learning (cpp/src/rsl_stages.hpp), each on hand-built
// inputs: peaks, loops, schedules, facts and rounds; and the whole loop's record of them.
#include <gtest/gtest.h>

#include <cmath>
#include <complex>
#include <nlohmann/json.hpp>
#include <random>
#include <string>
#include <vector>

#include "pcpg/math.hpp"
#include "pcpg/rsl.hpp"
#include "rsl_stages.hpp"
#include "test_signals.hpp"

namespace {

using pcpg::kTwoPi;
namespace rsl = pcpg::rsl;

using pcpg_test::make;
using pcpg_test::Signal;

rsl::Peak peak(double w, double A, double th = 0.0) { return {w, A, th, 0, {}}; }

// ---- find_fundamental ---------------------------------------------------------------------

TEST(FindFundamental, MissingFundamentalFromItsSecondAndThirdHarmonic) {
  const double w = 3.0;
  std::vector<std::vector<rsl::Peak>> peaks{{peak(2 * w, 1.0), peak(3 * w, 0.6)}};
  const Eigen::VectorXd weight = Eigen::VectorXd::Ones(1);
  const double wf = rsl::find_fundamental(peaks, weight, 1.0, 30.0, 100.0, 0.03, pcpg::RslTuning{});
  EXPECT_NEAR(wf, w, 1e-9);
  EXPECT_EQ(peaks[0][0].harmonic, 2);
  EXPECT_EQ(peaks[0][1].harmonic, 3);
}

TEST(FindFundamental, RefinedByLeastSquaresOverTheHarmonics) {
  std::vector<std::vector<rsl::Peak>> peaks{{peak(5.0, 1.0), peak(10.1, 1.0)}};
  const double wf = rsl::find_fundamental(peaks, Eigen::VectorXd::Ones(1), 1.0, 30.0, 100.0, 0.03, pcpg::RslTuning{});
  // Least squares of w ~ k f with equal energies: (5 + 2 * 10.1) / (1 + 4).
  EXPECT_NEAR(wf, (5.0 + 2 * 10.1) / 5.0, 1e-12);
}

TEST(FindFundamental, AChannelWithoutWeightCannotVeto) {
  // Channel 0 carries 4 rad/s and its harmonic; channel 1, which does not carry the rhythm
  // (weight 0), has a strong unrelated line at 7.3 rad/s.
  std::vector<std::vector<rsl::Peak>> peaks{{peak(4.0, 1.0), peak(8.0, 0.5)}, {peak(7.3, 3.0)}};
  Eigen::VectorXd weight(2);
  weight << 1.0, 0.0;
  EXPECT_NEAR(rsl::find_fundamental(peaks, weight, 1.0, 30.0, 100.0, 0.03, pcpg::RslTuning{}), 4.0, 1e-9);
  EXPECT_EQ(peaks[1][0].harmonic, 0);
  weight << 1.0, 1.0;  // with a vote, the line at 7.3 holds most of the energy and is explained
  EXPECT_NE(rsl::find_fundamental(peaks, weight, 1.0, 30.0, 100.0, 0.03, pcpg::RslTuning{}), 4.0);
}

TEST(FindFundamental, NoCommonDivisorInTheBandGivesNone) {
  std::vector<std::vector<rsl::Peak>> peaks{
      {peak(10.0, 1.0), peak(10.0 * std::sqrt(2.0), 1.0), peak(10.0 * std::sqrt(3.0), 1.0)}};
  // Three lines of equal energy without an integer relation in [6, 30]: none explains half.
  EXPECT_EQ(rsl::find_fundamental(peaks, Eigen::VectorXd::Ones(1), 6.0, 30.0, 100.0, 0.03, pcpg::RslTuning{}), 0.0);
  EXPECT_EQ(peaks[0][0].harmonic, 0);
}

TEST(FindFundamental, TuningChangesTheRule) {
  // Only the 6th harmonic and the 7th: the lowest explained harmonic is above 4, not taken ...
  std::vector<std::vector<rsl::Peak>> peaks{{peak(6.0, 1.0), peak(7.0, 1.0)}};
  pcpg::RslTuning t;
  EXPECT_EQ(rsl::find_fundamental(peaks, Eigen::VectorXd::Ones(1), 0.9, 1.1, 100.0, 0.03, t), 0.0);
  t.highest_lowest_harmonic = 6;  // ... unless the tuning allows it
  EXPECT_NEAR(rsl::find_fundamental(peaks, Eigen::VectorXd::Ones(1), 0.9, 1.1, 100.0, 0.03, t), 1.0, 1e-9);
}

// ---- merge_and_prune, snap_to_loop --------------------------------------------------------

TEST(MergeAndPrune, ClosePeaksAddAsPhasorsAndWeakOnesGo) {
  std::vector<rsl::Peak> raw{peak(5.0, 0.3, 0.0), peak(5.05, 0.2, 0.0), peak(9.0, 0.01), peak(12.0, 0.5, 1.0),
                             peak(12.1, 0.5, 1.0 + pcpg::kPi)};
  raw[0].oscillators = {0};
  raw[1].oscillators = {1};
  const auto out = rsl::merge_and_prune(raw, 0.02, 0.02);
  ASSERT_EQ(out.size(), 1u);  // 9.0 too weak; the 12 pair cancels
  EXPECT_NEAR(out[0].A, 0.5, 1e-12);
  EXPECT_NEAR(out[0].w, (0.3 * 5.0 + 0.2 * 5.05) / 0.5, 1e-12);
  EXPECT_EQ(out[0].oscillators, (std::vector<int>{0, 1}));
}

TEST(SnapToLoop, AFundamentalNearNPeriodsOfTheLoopIsExactlyN) {
  const double L = 6.0;
  EXPECT_NEAR(rsl::snap_to_loop(kTwoPi * 5.1 / L, L, 0.2), kTwoPi * 5.0 / L, 1e-12);
  EXPECT_NEAR(rsl::snap_to_loop(kTwoPi * 5.3 / L, L, 0.2), kTwoPi * 5.3 / L, 1e-12);  // too far off 5 and 6
  EXPECT_EQ(rsl::snap_to_loop(0.0, L, 0.2), 0.0);
}

// ---- shorter_period_factor, relabel_harmonics ---------------------------------------------

TEST(ShorterPeriodFactor, ANoisyRhythmLearnedAtAThirdIsTakenAtItsEstimate) {
  // A 0.55 s wave under noise: oscillators that settled at a third of it (drift and noise read
  // as its "first and second harmonics") are taken three times faster, as the estimate says.
  const double T = 0.55, w = kTwoPi / T;
  std::mt19937 rng(3);
  std::normal_distribution<double> noise(0.0, 0.4);
  const Signal s = make(6.0, 30.0, 2, [&](double t, int c) { return std::sin(w * t + c) + noise(rng); });
  const pcpg::Normalization norm = pcpg::compute_normalization(s.view());
  const std::vector<int> active{0, 1};
  const Eigen::VectorXd weight = Eigen::VectorXd::Ones(2);
  const pcpg::RslTuning t;
  EXPECT_EQ(rsl::shorter_period_factor(s.view(), norm, active, weight, w / 3, w, 0.03, 0.3, t), 3);
  EXPECT_EQ(rsl::shorter_period_factor(s.view(), norm, active, weight, w / 2, w * 1.01, 0.03, 0.3, t), 2);
  // no multiple of the found fundamental near the estimate, or the estimate itself: unchanged
  EXPECT_EQ(rsl::shorter_period_factor(s.view(), norm, active, weight, w / 2.5, w, 0.03, 0.3, t), 1);
  EXPECT_EQ(rsl::shorter_period_factor(s.view(), norm, active, weight, w, w, 0.03, 0.3, t), 1);
  pcpg::RslTuning only_halves = t;
  only_halves.subharmonic_factors = 2;
  EXPECT_EQ(rsl::shorter_period_factor(s.view(), norm, active, weight, w / 3, w, 0.03, 0.3, only_halves), 1);
}

TEST(ShorterPeriodFactor, AWeakFundamentalUnderItsSecondHarmonicStays) {
  // sin 2wt + 0.25 sin wt repeats only after 2 pi / w, though the estimate may take half of it:
  // half a period later the weak fundamental is inverted, and the periodicity says so.
  const double w = kTwoPi / 1.2;
  const Signal s = make(12.0, 50.0, 1, [&](double t, int) { return std::sin(2 * w * t) + 0.25 * std::sin(w * t); });
  const pcpg::Normalization norm = pcpg::compute_normalization(s.view());
  EXPECT_EQ(rsl::shorter_period_factor(s.view(), norm, {0}, Eigen::VectorXd::Ones(1), w, 2 * w, 0.03, 0.3, pcpg::RslTuning{}),
            1);
  // the same signal without its fundamental does repeat at half the period
  const Signal h = make(12.0, 50.0, 1, [&](double t, int) { return std::sin(2 * w * t); });
  const pcpg::Normalization hn = pcpg::compute_normalization(h.view());
  EXPECT_EQ(rsl::shorter_period_factor(h.view(), hn, {0}, Eigen::VectorXd::Ones(1), w, 2 * w, 0.03, 0.3, pcpg::RslTuning{}),
            2);
}

TEST(ShorterPeriodFactor, AnEstimateAFewPerCentOffTheMultipleNeedsTheShorterLagToRepeatAtLeastAsWell) {
  // A short take: a 0.9 s wave under a slow drift (a raise), five periods. The oscillators'
  // half of it, 3.5 % off half the estimate, is raised only because the wave repeats better one
  // period later than two (the drift grows with the lag).
  const double w = kTwoPi / 0.9;
  std::mt19937 rng(5);
  std::normal_distribution<double> noise(0.0, 0.05);
  const Signal s = make(4.5, 15.0, 1, [&](double t, int) { return std::sin(w * t) + 0.3 * t + noise(rng); });
  const pcpg::Normalization norm = pcpg::compute_normalization(s.view());
  const Eigen::VectorXd one = Eigen::VectorXd::Ones(1);
  const pcpg::RslTuning t;
  EXPECT_EQ(rsl::shorter_period_factor(s.view(), norm, {0}, one, w / 2 * 1.035, w, 0.03, 0.3, t), 2);
  pcpg::RslTuning strict = t;
  strict.estimate_multiple = 0.03;  // the integer tolerance alone: unchanged
  EXPECT_EQ(rsl::shorter_period_factor(s.view(), norm, {0}, one, w / 2 * 1.035, w, 0.03, 0.3, strict), 1);
  // A weak fundamental under its second harmonic and noise repeats a little worse half a period
  // later (periodicity 0.865 against 0.879), within the spread (0.028): with the estimate at the
  // multiple that is allowed, 4 % off it is not.
  const double v = kTwoPi / 1.2;
  std::mt19937 rng2(11);
  std::normal_distribution<double> noise2(0.0, 0.3);
  const Signal h = make(12.0, 50.0, 1,
                        [&](double t, int) { return std::sin(2 * v * t) + 0.05 * std::sin(v * t) + noise2(rng2); });
  const pcpg::Normalization hn = pcpg::compute_normalization(h.view());
  EXPECT_EQ(rsl::shorter_period_factor(h.view(), hn, {0}, one, v, 2 * v, 0.03, 0.3, t), 2);
  EXPECT_EQ(rsl::shorter_period_factor(h.view(), hn, {0}, one, v, 2 * v * 0.96, 0.03, 0.3, t), 1);
}

TEST(ShorterPeriodFactor, NothingIsRaisedToALagThatDoesNotRepeat) {
  // Noise repeats at no lag: the spread (1 - p) / sqrt(n) of a periodicity near 0 would allow
  // any lag, but one below min_periodicity is no period to raise to.
  std::mt19937 rng(7);
  std::normal_distribution<double> noise(0.0, 1.0);
  const Signal s = make(20.0, 30.0, 1, [&](double, int) { return noise(rng); });
  const pcpg::Normalization norm = pcpg::compute_normalization(s.view());
  const double w = kTwoPi / 0.5;
  EXPECT_EQ(rsl::shorter_period_factor(s.view(), norm, {0}, Eigen::VectorXd::Ones(1), w / 3, w, 0.03, 0.3,
                                       pcpg::RslTuning{}),
            1);
  EXPECT_EQ(rsl::shorter_period_factor(s.view(), norm, {0}, Eigen::VectorXd::Ones(1), w / 3, w, 0.03, -1.0,
                                       pcpg::RslTuning{}),
            3);  // without the floor, the spread would let it through
}

TEST(AnchorToEstimate, AFundamentalAFewPerCentOffIsTakenAtTheEstimateWhereTheRecordingRepeatsBetter) {
  const double w = kTwoPi / 0.65;
  std::mt19937 rng(13);
  std::normal_distribution<double> noise(0.0, 0.3);
  const Signal s = make(6.0, 30.0, 1, [&](double t, int) { return std::sin(w * t) + 0.4 * std::sin(2 * w * t) + noise(rng); });
  const pcpg::Normalization norm = pcpg::compute_normalization(s.view());
  const Eigen::VectorXd one = Eigen::VectorXd::Ones(1);
  const pcpg::RslTuning t;
  EXPECT_EQ(rsl::anchor_to_estimate(s.view(), norm, {0}, one, 1.045 * w, w, 0.03, 0.3, t), w);
  // within the integer tolerance, or further off than estimate_multiple: the oscillators' own
  EXPECT_EQ(rsl::anchor_to_estimate(s.view(), norm, {0}, one, 1.02 * w, w, 0.03, 0.3, t), 1.02 * w);
  EXPECT_EQ(rsl::anchor_to_estimate(s.view(), norm, {0}, one, 1.1 * w, w, 0.03, 0.3, t), 1.1 * w);
  // an estimate where the recording repeats worse than at the oscillators' fundamental
  EXPECT_EQ(rsl::anchor_to_estimate(s.view(), norm, {0}, one, w, 1.045 * w, 0.03, 0.3, t), w);
  // no estimate
  EXPECT_EQ(rsl::anchor_to_estimate(s.view(), norm, {0}, one, w, 0.0, 0.03, 0.3, t), w);
  // nor where the estimate repeats less than min_periodicity (here 0.99: this noisy wave less)
  EXPECT_EQ(rsl::anchor_to_estimate(s.view(), norm, {0}, one, 1.045 * w, w, 0.03, 0.99, t), 1.045 * w);
}

TEST(RelabelHarmonics, MultiplesOfTheFactorStayHarmonicsTheRestDoNot) {
  std::vector<std::vector<rsl::Peak>> peaks{{peak(1.0, 1.0), peak(3.0, 1.0)}, {peak(6.0, 1.0), peak(0.5, 1.0)}};
  peaks[0][0].harmonic = 1;
  peaks[0][1].harmonic = 3;
  peaks[1][0].harmonic = 6;
  peaks[1][1].harmonic = 0;
  rsl::relabel_harmonics(peaks, 3);
  EXPECT_EQ(peaks[0][0].harmonic, 0);
  EXPECT_EQ(peaks[0][1].harmonic, 1);
  EXPECT_EQ(peaks[1][0].harmonic, 2);
  EXPECT_EQ(peaks[1][1].harmonic, 0);
}

// ---- splice_period (the splice itself: pcpg::splice_loop, test_metrics.cpp) -------------------

TEST(SplicePeriod, TheRecordingsOwnPeriodAnchorsTheLoop) {
  // Within 3 % of the estimate, of its multiple or of its fraction: that, not the round's.
  EXPECT_DOUBLE_EQ(rsl::splice_period(0.597, 0.613, 0.03), 0.613);
  EXPECT_DOUBLE_EQ(rsl::splice_period(1.21, 0.613, 0.03), 2 * 0.613);
  EXPECT_DOUBLE_EQ(rsl::splice_period(0.31, 0.613, 0.03), 0.613 / 2);
  // The rounds found another rhythm: theirs.
  EXPECT_DOUBLE_EQ(rsl::splice_period(0.8, 0.613, 0.03), 0.8);
  EXPECT_DOUBLE_EQ(rsl::splice_period(0.8, 0.0, 0.03), 0.8);
}

// ---- plan_first_round, schedule_round -----------------------------------------------------

pcpg::PeriodEstimate estimate_with_acf(double period, double at_period, double at_double) {
  pcpg::PeriodEstimate e;
  e.found = true;
  e.period = period;
  e.lag_step = period / 10.0;
  e.acf.assign(40, 0.0);
  e.acf[10] = at_period;
  e.acf[20] = at_double;
  return e;
}

TEST(PlanFirstRound, HarmonicsOfTheEstimateUpToTheCeiling) {
  pcpg::RslOptions o;
  o.initial_oscillators = 8;
  std::mt19937 rng(0);
  const auto e = estimate_with_acf(1.0, 0.9, 0.8);
  const auto first = rsl::plan_first_round(e, {0, 2}, 3, 20.0, 3.5 * kTwoPi, o, rng);
  ASSERT_EQ(first.suggest.size(), 3u);
  EXPECT_TRUE(first.suggest[1].empty());  // not moving
  ASSERT_EQ(first.suggest[0].size(), 3u);  // 1, 2, 3 x (the ceiling is at 3.5)
  for (int k = 1; k <= 3; ++k) {
    EXPECT_NEAR(first.suggest[0][static_cast<size_t>(k - 1)].w, k * kTwoPi, 1e-12);
    EXPECT_EQ(first.suggest[0][static_cast<size_t>(k - 1)].harmonic, k);
    EXPECT_EQ(first.suggest[0][static_cast<size_t>(k - 1)].A, 0.0);
  }
  EXPECT_NEAR(first.slowest, kTwoPi, 1e-12);
}

TEST(PlanFirstRound, HalfTheEstimateWhereTheRecordingRepeatsBetterAtTwoPeriods) {
  pcpg::RslOptions o;
  std::mt19937 rng(0);
  const auto e = estimate_with_acf(1.0, 0.6, 0.9);
  const auto first = rsl::plan_first_round(e, {0}, 1, 20.0, 12.0 * kTwoPi, o, rng);
  EXPECT_NEAR(first.slowest, kTwoPi / 2.0, 1e-12);
  const auto& list = first.suggest[0];
  EXPECT_NEAR(list.back().w, kTwoPi / 2.0, 1e-12);
  EXPECT_EQ(list.back().harmonic, 0);
  // Too short for two periods of twice the estimate: no half.
  const auto short_first = rsl::plan_first_round(e, {0}, 1, 3.0, 12.0 * kTwoPi, o, rng);
  EXPECT_NEAR(short_first.slowest, kTwoPi, 1e-12);
}

TEST(ScheduleRound, WholeStepsAndWholePassesOfTheLoop) {
  pcpg::RslOptions o;
  const double loop = 2.4, period = 0.8;
  const auto s0 = rsl::schedule_round(0, period, loop, o);
  const auto s1 = rsl::schedule_round(1, period, loop, o);
  for (const auto& s : {s0, s1}) {
    EXPECT_NEAR(s.round_time, s.main_part + s.chunks * s.chunk, 1e-9);
    EXPECT_NEAR(std::remainder(s.chunk / o.dt, 1.0), 0.0, 1e-6);
    EXPECT_NEAR(std::remainder(s.main_part / o.dt, 1.0), 0.0, 1e-6);
    EXPECT_GE(s.short_count, 2);
    EXPECT_LE(s.short_count, s.chunks);
  }
  // Round 0 reads a short tail (three periods); later rounds whole passes of >= min_read_time.
  EXPECT_NEAR(s0.chunks * s0.chunk, 3.0 * period, 0.05);
  const double read = s1.chunks * s1.chunk;
  EXPECT_GE(read, o.min_read_time - 0.05);
  EXPECT_NEAR(std::remainder(read / loop, 1.0), 0.0, 0.02);
  EXPECT_NEAR(s1.round_time, o.round_periods * period, 0.05);
}

TEST(ScheduleRound, ATailOfOnePassIsNeverShortOfIt) {
  // A 45 s take: a loop of twenty 2 s periods, longer than min_read_time, is read over one pass.
  // Rounded to the nearest step the samples spanned 40.000 s of a 40.0003 s loop, and
  // read_oscillators found no whole pass in the tail (the rounds' fundamental then alternated
  // between 0.500 and 0.505 Hz).
  pcpg::RslOptions o;
  for (double loop : {40.0003, 39.9, 40.07, 12.345, 25.5}) {
    const double period = loop / 20.0;
    const auto s = rsl::schedule_round(1, period, loop, o);
    EXPECT_GE(s.chunks * s.chunk, loop - 1e-9) << loop;
    EXPECT_LT(s.chunks * s.chunk, loop + s.chunks * o.dt) << loop;
  }
}

// ---- run_round, read_oscillators ----------------------------------------------------------

TEST(RoundEpsilon, FastUntilSettledAndNeverFasterThanHalfTheRhythm) {
  pcpg::RslOptions o;  // first_round_epsilon 2, gains.epsilon 0.9, max_tracking_ratio 0.5
  const double fast = kTwoPi * 1.0;  // 1 Hz: the bound 2 (0.5 w)^2 = 19.7 does not bind
  EXPECT_DOUBLE_EQ(rsl::round_epsilon(false, fast, o), 2.0);
  EXPECT_DOUBLE_EQ(rsl::round_epsilon(true, fast, o), 0.9);
  const double slow = kTwoPi * 0.22;  // 2 (0.5 w)^2 = 0.955
  EXPECT_NEAR(rsl::round_epsilon(false, slow, o), 0.5 * slow * slow, 1e-12);
  EXPECT_DOUBLE_EQ(rsl::round_epsilon(true, slow, o), 0.9);
  const double slowest = kTwoPi * 0.2;  // 0.79: binds the settled rounds too
  EXPECT_NEAR(rsl::round_epsilon(true, slowest, o), 0.5 * slowest * slowest, 1e-12);
  // the loop's natural frequency sqrt(eps / 2) is then half the rhythm's
  EXPECT_NEAR(std::sqrt(rsl::round_epsilon(false, slow, o) / 2.0), 0.5 * slow, 1e-12);
  o.tuning.max_tracking_ratio = 1e9;
  EXPECT_DOUBLE_EQ(rsl::round_epsilon(false, slow, o), 2.0);
}

TEST(RunRound, SamplesTheTailOnceAndReadsTheOscillatorsSpeed) {
  const double w = kTwoPi * 1.25;
  const Signal s = make(8.0, 100.0, 1, [&](double t, int) { return std::sin(w * t); });
  pcpg::RslOptions o;
  o.min_round_time = 20.0;
  pcpg::LearnerOptions lo;
  lo.gains.epsilon = 0.9;
  pcpg::Learner learner({1}, lo);
  const pcpg::Normalization norm = pcpg::compute_normalization(s.view());
  learner.set_normalization(norm.mean, norm.scale);
  Eigen::VectorXd x(1), y(1), wv(1), a(1), p(1), c(1);
  x << 0.0; y << -1.0; wv << w * 1.01; a << 0.5; p << 0.0; c << 0.0;
  learner.set_state(x, y, wv, a, p, c);
  const auto schedule = rsl::schedule_round(1, kTwoPi / w, 8.0, o);
  rsl::RoundSamples samples;
  pcpg::History history;
  std::string message;
  const double loop = s.view().duration();
  ASSERT_EQ(rsl::run_round(learner, s.view(), schedule, 0.0, loop, o, {}, &samples, &history, &message),
            pcpg::Result::Ok)
      << message;
  ASSERT_EQ(static_cast<int>(samples.time.size()), schedule.chunks);
  EXPECT_NEAR(samples.time.back(), schedule.round_time, 1e-6);
  EXPECT_NEAR(samples.time[1] - samples.time[0], schedule.chunk, 1e-9);
  // The history covers the whole round.
  EXPECT_NEAR(history.time[history.time.size() - 1], schedule.round_time, schedule.round_time / 50.0);
  const auto reading = rsl::read_oscillators(samples, schedule, history, loop, o.tuning);
  EXPECT_NEAR(reading.loop_speed[0] / w, 1.0, 2e-3);
  EXPECT_GT(std::abs(reading.mean_phasor[0]), 0.5);
}

// ---- evaluate_round, resuggest ----------------------------------------------------------------

TEST(EvaluateRound, APatternEqualToTheSignalHasNoErrorAndItsResidualNoSuggestion) {
  const double w = kTwoPi * 1.0;
  const Signal s = make(6.01, 100.0, 1, [&](double t, int) { return 0.5 + std::sin(w * t) + 0.3 * std::sin(2 * w * t + 0.7); });
  const pcpg::Normalization norm = pcpg::compute_normalization(s.view());
  // The signal's own components; at the end of a 6 s round (loop 6 s) the fundamental's phase is w 6.
  std::vector<pcpg::Channel> ch(1);
  ch[0].name = "a";
  ch[0].offset = 0.5;
  ch[0].components = {{1, 1.0, 0.0}, {2, 0.3, 0.7}};
  const pcpg::Pattern pattern(w, ch, "{}");
  const Eigen::VectorXd weight = Eigen::VectorXd::Ones(1);
  const double loop = s.view().duration();
  const double round_time = 3.0 * loop;
  const double phi_end = w * std::fmod(round_time, loop);
  const auto fit = rsl::evaluate_round(pattern, s.view(), norm, {0}, weight, 0.0, loop, round_time, w, 12.0 * w, phi_end,
                                       pcpg::RslTuning{});
  EXPECT_LT(fit.error, 0.02);
  EXPECT_LT(fit.loop_error, 0.02);
  EXPECT_LT(fit.residual.cwiseAbs().maxCoeff(), 0.05);

  // A pattern without the second harmonic: its error is large, and re-suggestion adds an
  // oscillator at 2 w with the residual's amplitude (normalised units).
  std::vector<pcpg::Channel> ch1 = ch;
  ch1[0].components = {{1, 1.0, 0.0}};
  const pcpg::Pattern partial(w, ch1, "{}");
  const auto fit1 = rsl::evaluate_round(partial, s.view(), norm, {0}, weight, 0.0, loop, round_time, w, 12.0 * w,
                                        phi_end, pcpg::RslTuning{});
  EXPECT_GT(fit1.error, 0.2);
  std::vector<std::vector<rsl::Peak>> peaks{{{w, 1.0 / norm.scale[0], 0.0, 1, {0}}}};
  rsl::FrozenPattern frozen;
  frozen.phi_end = phi_end;
  frozen.strongest = 1.0;
  frozen.strongest_channel = 0;
  pcpg::RslOptions o;
  const auto next = rsl::resuggest(peaks, fit1, frozen, {0}, 1, w, 12.0 * w, 0.0, true, 0, loop, o);
  ASSERT_GE(next.additions, 1);
  // The strongest addition (they are added strongest first, after the survivor) is the missing
  // harmonic; an off-harmonic line may follow (the error is above tolerance).
  const auto& added = next.next[0][1];
  EXPECT_EQ(added.harmonic, 2);
  EXPECT_NEAR(added.w, 2 * w, 1e-12);
  EXPECT_NEAR(added.A, 0.3 / norm.scale[0], 0.02);
  EXPECT_EQ(next.ref_channel, 0);
  EXPECT_EQ(next.next[0][static_cast<size_t>(next.ref_slot)].harmonic, 1);
}

TEST(Resuggest, AMissingFundamentalGetsAReferenceAtZeroAmplitude) {
  const double w = 2.0;
  rsl::RoundFit fit;
  fit.residual = Eigen::MatrixXd::Zero(1, 64);
  fit.phase = Eigen::VectorXd::LinSpaced(64, 0.0, 6.0);
  fit.step = 0.05;
  fit.window = 3.2;
  fit.error = 0.01;
  std::vector<std::vector<rsl::Peak>> peaks{{{2 * w, 0.8, 0.1, 2, {0}}, {3 * w, 0.4, 0.2, 3, {1}}}};
  rsl::FrozenPattern frozen;  // strongest < 0: no k = 1 component
  frozen.phi_end = 0.3;
  pcpg::RslOptions o;
  const auto next = rsl::resuggest(peaks, fit, frozen, {0}, 1, w, 12.0 * w, 0.0, false, 0, 10.0, o);
  ASSERT_EQ(next.next[0].size(), 3u);
  EXPECT_EQ(next.ref_slot, 0);
  EXPECT_EQ(next.next[0][0].harmonic, 1);
  EXPECT_EQ(next.next[0][0].A, 0.0);
  EXPECT_NEAR(next.next[0][0].w, w, 1e-12);
  EXPECT_EQ(next.additions, 0);
}

TEST(Resuggest, NoOffHarmonicLineBelowTheSlowestFundamental) {
  // The residual holds one line, at w / 4, below the slowest fundamental the recording can hold
  // (two periods of it): an oscillator started there drifts to 0 and takes the channel's mean
  // from the offset. Allowed down to 0.1 w, it is suggested; from 0.5 w up, nothing is. The
  // window holds two of its periods, so that it leaks little into the other frequencies.
  const double w = 2.0;
  const int n = 800;
  rsl::RoundFit fit;
  fit.window = 8.0 * kTwoPi / w;
  fit.step = fit.window / n;
  fit.phase.resize(n);
  fit.residual.resize(1, n);
  for (int j = 0; j < n; ++j) {
    fit.phase[j] = w * j * fit.step;
    fit.residual(0, j) = 0.15 * std::sin(0.25 * w * j * fit.step);
  }
  fit.error = 0.5;
  std::vector<std::vector<rsl::Peak>> peaks{{{w, 1.0, 0.0, 1, {0}}}};
  rsl::FrozenPattern frozen;
  frozen.strongest = 1.0;
  frozen.strongest_channel = 0;
  pcpg::RslOptions o;
  o.band_low = 0.01;
  const auto low = rsl::resuggest(peaks, fit, frozen, {0}, 1, w, 12.0 * w, 0.1 * w, true, 0, fit.window, o);
  ASSERT_EQ(low.additions, 1);
  EXPECT_EQ(low.next[0].back().harmonic, 0);
  EXPECT_NEAR(low.next[0].back().w, 0.25 * w, 0.05);
  const auto high = rsl::resuggest(peaks, fit, frozen, {0}, 1, w, 12.0 * w, 0.5 * w, true, 0, fit.window, o);
  EXPECT_EQ(high.additions, 0);
  for (const auto& g : high.next[0]) EXPECT_GE(g.w, 0.5 * w) << "an oscillator at " << g.w;
}

// ---- decide, decision_text, choose_kept_round -----------------------------------------------

TEST(Decide, EachReasonAndItsWords) {
  pcpg::RslOptions o;
  o.max_rounds = 4;
  rsl::RoundFacts f;
  f.round = 1;
  f.error = 0.01;
  f.stable = true;
  f.fundamental = kTwoPi;
  EXPECT_EQ(rsl::decide(f, o), pcpg::StopReason::Converged);
  f.merged = 2;  // merged oscillators learn one more round first, while the error improves
  f.improving = true;
  EXPECT_EQ(rsl::decide(f, o), pcpg::StopReason::Continue);
  f.improving = false;
  f.merged = 0;
  f.error = 0.2;
  EXPECT_EQ(rsl::decide(f, o), pcpg::StopReason::NoImprovement);
  f.improving = true;
  EXPECT_EQ(rsl::decide(f, o), pcpg::StopReason::Continue);
  f.round = 3;
  EXPECT_EQ(rsl::decide(f, o), pcpg::StopReason::RoundBudget);
  for (auto reason : {pcpg::StopReason::Converged, pcpg::StopReason::NoImprovement, pcpg::StopReason::RoundBudget,
                      pcpg::StopReason::FundamentalLost, pcpg::StopReason::NoFundamental, pcpg::StopReason::TooShort}) {
    EXPECT_EQ(rsl::decision_text(reason, f, o).rfind("stop: ", 0), 0u) << pcpg::to_string(reason);
  }
  f.round = 1;
  f.stable = false;
  f.additions = 3;
  const std::string next = rsl::decision_text(pcpg::StopReason::Continue, f, o);
  EXPECT_EQ(next.rfind("next round:", 0), 0u);
  EXPECT_NE(next.find("fundamental moved to 1 Hz"), std::string::npos) << next;
  EXPECT_NE(next.find("3 oscillator(s) suggested"), std::string::npos) << next;
  EXPECT_STREQ(pcpg::to_string(pcpg::StopReason::NoImprovement), "no_improvement");
}

pcpg::RslRound round_with(double error, double loop_error, double deviation) {
  pcpg::RslRound r;
  r.error = error;
  r.loop_error = loop_error;
  r.tempo_deviation = deviation;
  return r;
}

TEST(ChooseKeptRound, LowestConfirmedErrorAndTheLaterOnATie) {
  const pcpg::RslTuning t;
  // A steady beat: judged by the loop error.
  std::vector<pcpg::RslRound> rounds{round_with(0.2, 0.10, 0.0), round_with(0.2, 0.05, 0.0), round_with(0.2, 0.08, 0.0)};
  EXPECT_EQ(rsl::choose_kept_round(rounds, {1.0, 1.0, 1.0}, 0.0, t), 1);
  // Round 1's fundamental was not confirmed by round 2 (1 % away): the last round ...
  EXPECT_EQ(rsl::choose_kept_round(rounds, {1.0, 1.0, 1.01}, 0.0, t), 2);
  // ... unless the recording's own estimate confirms it; a round at a third of the estimate's
  // period (a harmonic) is not confirmed by it.
  EXPECT_EQ(rsl::choose_kept_round(rounds, {1.0, 1.0, 1.01}, 1.0, t), 1);
  std::vector<pcpg::RslRound> harmonic{round_with(0.2, 0.05, 0.0), round_with(0.2, 0.04, 0.0),
                                        round_with(0.2, 0.08, 0.0)};
  EXPECT_EQ(rsl::choose_kept_round(harmonic, {1.0, 3.0, 3.3}, 1.0, t), 0);
  // A tie within 2 % goes to the later round.
  rounds[1].loop_error = 0.079;
  EXPECT_EQ(rsl::choose_kept_round(rounds, {1.0, 1.0, 1.0}, 0.0, t), 2);
  // A drifting beat: judged by the last periods' error.
  std::vector<pcpg::RslRound> drift{round_with(0.05, 0.3, 1.0), round_with(0.09, 0.01, 1.0)};
  EXPECT_EQ(rsl::choose_kept_round(drift, {1.0, 1.0}, 0.0, t), 0);
  // A round without a fundamental is never kept; none at all gives -1.
  EXPECT_EQ(rsl::choose_kept_round(rounds, {1.0, 0.0, 0.0}, 0.0, t), 0);
  EXPECT_EQ(rsl::choose_kept_round(rounds, {0.0, 0.0, 0.0}, 0.0, t), -1);
}

// ---- The whole loop's record --------------------------------------------------------------------

TEST(PlanFinalRound, TheLastWholePeriodsUnlessTheLoopAlreadyIsThem) {
  // 10.3 s at a 1 s period: the last 10 whole periods start at 0.3 s
  rsl::FinalLoop f = rsl::plan_final_round(10.3, 1.0, 0.0, 8.0, false);
  EXPECT_TRUE(f.run);
  EXPECT_EQ(f.whole, 10);
  EXPECT_NEAR(f.start, 0.3, 1e-12);
  EXPECT_NEAR(f.length, 10.0, 1e-12);
  EXPECT_FALSE(rsl::plan_final_round(10.3, 1.0, 0.3, 10.0, false).run);   // the loop is that window
  EXPECT_FALSE(rsl::plan_final_round(10.3, 1.0, 0.0, 8.0, true).run);     // a tempo-corrected copy
  EXPECT_FALSE(rsl::plan_final_round(1.9, 1.0, 0.0, 1.0, false).run);     // one whole period only
  EXPECT_FALSE(rsl::plan_final_round(10.3, 0.0, 0.0, 8.0, false).run);    // no period
}

TEST(KeepFinalRound, KeptOnlyWhenItConfirmsTheFundamental) {
  const pcpg::RslTuning t;
  EXPECT_EQ(rsl::keep_final_round({6.0, 6.3, 6.3 * (1 + 0.5 * t.confirm_fundamental)}, 2, t), 2);
  EXPECT_EQ(rsl::keep_final_round({6.0, 6.3, 6.3 * (1 + 2.0 * t.confirm_fundamental)}, 2, t), -1);
  EXPECT_EQ(rsl::keep_final_round({6.0, 0.0, 6.3}, 2, t), -1);  // the round before found none
  EXPECT_EQ(rsl::keep_final_round({6.0, 6.3}, -1, t), -1);     // no final round
}

TEST(LearnRsl, EveryRoundRecordsWhyAndTheLastOneStops) {
  const double w = kTwoPi * 0.9;
  const Signal s = make(12.0, 60.0, 2, [&](double t, int c) {
    return c == 0 ? std::sin(w * t) + 0.4 * std::sin(2 * w * t + 1.0) : 0.5 * std::cos(w * t);
  });
  pcpg::RslOptions o;
  o.max_rounds = 4;
  pcpg::RslResult result;
  std::string message;
  ASSERT_EQ(pcpg::learn_rsl(s.view(), {"a", "b"}, o, &result, {}, &message), pcpg::Result::Ok) << message;
  ASSERT_FALSE(result.rounds.empty());
  for (size_t i = 0; i + 1 < result.rounds.size(); ++i) {
    EXPECT_EQ(result.rounds[i].stop, pcpg::StopReason::Continue);
    EXPECT_EQ(result.rounds[i].decision.rfind("next round:", 0), 0u);
  }
  EXPECT_NE(result.rounds.back().stop, pcpg::StopReason::Continue);
  EXPECT_EQ(result.rounds.back().decision.rfind("stop: ", 0), 0u);
  EXPECT_NEAR(result.pattern->fundamental() / w, 1.0, 1e-3);
  const auto prov = nlohmann::json::parse(result.pattern->provenance());
  EXPECT_EQ(prov.at("rounds_schema"), "rsl-rounds/1");
  EXPECT_EQ(prov.at("rounds").size(), result.rounds.size());
  EXPECT_EQ(prov.at("rounds").back().at("stop"), pcpg::to_string(result.rounds.back().stop));
  EXPECT_EQ(prov.at("best_round"), result.best_round);
}

TEST(LearnRsl, TheFinalRoundLearnsTheRecordingsLastWholePeriods) {
  // 3.6 periods whose first second is 30 % larger: a loop of whole periods with a clean seam
  // avoids it, while the recording's cycle (the mean of its last three whole periods, from
  // 0.6 s, which pcpg.metrics.waveform_error folds) holds 0.4 s of it. The final round replays
  // those three periods and its pattern is their mean cycle.
  const double T = 1.0, w = kTwoPi / T;
  const auto f = [&](double t, int c) {
    const double a = t < 1.0 ? 1.3 : 1.0;
    return c == 0 ? a * std::sin(w * t) : 0.5 * a * std::sin(w * t + 0.7);
  };
  const Signal s = make(3.6 * T + 1e-9, 50.0, 2, f);
  const double D = s.view().duration();
  pcpg::RslOptions o;
  pcpg::RslResult result;
  std::string message;
  ASSERT_EQ(pcpg::learn_rsl(s.view(), {"a", "b"}, o, &result, {}, &message), pcpg::Result::Ok) << message;
  ASSERT_GE(result.rounds.size(), 2u);
  const pcpg::RslRound& last = result.rounds.back();
  EXPECT_NE(last.decision.find("final round on the recording's last 3 whole periods"), std::string::npos) << last.decision;
  EXPECT_EQ(result.best_round, last.index);
  // Only the final round holds its frequencies.
  EXPECT_TRUE(last.frequency_held);
  for (size_t r = 0; r + 1 < result.rounds.size(); ++r) EXPECT_FALSE(result.rounds[r].frequency_held) << r;
  const double period = kTwoPi / result.pattern->fundamental();
  EXPECT_NEAR(period / T, 1.0, 0.01);
  EXPECT_NEAR(last.loop_length, 3.0 * period, 1e-9);
  EXPECT_NEAR(last.loop_start, D - 3.0 * period, 1e-9);
  // The first harmonic of that mean cycle, against the learned one (channel a).
  const int bins = 400;
  std::complex<double> z = 0.0;
  for (int m = 0; m < 3; ++m)
    for (int b = 0; b < bins; ++b) {
      const double t = D - 3.0 * period + (m + (b + 0.5) / bins) * period;
      z += f(t, 0) * std::polar(1.0, -kTwoPi * (b + 0.5) / bins);
    }
  const double folded = 2.0 * std::abs(z) / (3.0 * bins);
  ASSERT_GT(folded, 1.03);  // the larger first second shows in the cycle
  double learned = 0.0;
  for (const pcpg::Component& k : result.pattern->channel(0).components)
    if (k.harmonic == 1) learned = k.amplitude;
  EXPECT_NEAR(learned, folded, 0.01);
}

}  // namespace
