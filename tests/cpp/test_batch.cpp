// Batch integration over a looped demonstration: bounded history, validation, cancellation.
#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <string>
#include <vector>

#include "pcpg/batch.hpp"
#include "pcpg/math.hpp"

namespace {

using pcpg::BatchOptions;
using pcpg::History;
using pcpg::Learner;
using pcpg::Result;
using pcpg::SignalView;

struct Recording {
  std::vector<double> times, values;  // values: (samples, channels) row-major
  int channels = 0;
  SignalView view() const {
    return {times.data(), values.data(), static_cast<int>(times.size()), channels};
  }
};

/// Two channels sampled at `rate` Hz for `seconds`: 0.4 + 0.3 sin(w t) and -0.2 cos(w t).
Recording recording(double seconds, double rate, double w = 2.0 * pcpg::kPi) {
  Recording r;
  r.channels = 2;
  const int n = static_cast<int>(std::lround(seconds * rate)) + 1;
  for (int k = 0; k < n; ++k) {
    const double t = k / rate;
    r.times.push_back(t);
    r.values.push_back(0.4 + 0.3 * std::sin(w * t));
    r.values.push_back(-0.2 * std::cos(w * t));
  }
  return r;
}

Learner two_channel_learner() {
  Learner l({2, 1});
  Eigen::VectorXd w(3);
  w << 5.0, 12.0, 6.0;
  EXPECT_EQ(l.set_frequencies(w), Result::Ok);
  return l;
}

TEST(Batch, HistoryIsBoundedByTheRecordInterval) {
  const Recording rec = recording(3.0, 100.0);
  for (double interval : {0.1, 0.5, 2.0}) {
    Learner l = two_channel_learner();
    BatchOptions o;
    o.duration = 10.0;
    o.dt = 1e-3;
    o.record_interval = interval;
    History h;
    std::string message;
    ASSERT_EQ(pcpg::integrate(l, rec.view(), o, &h, {}, &message), Result::Ok) << message;
    const long expected = std::lround(o.duration / interval) + 1;  // the start and each interval
    EXPECT_EQ(h.time.size(), expected) << "interval " << interval;
    EXPECT_EQ(h.frequency.rows(), expected);
    EXPECT_EQ(h.frequency.cols(), l.oscillators());
    EXPECT_EQ(h.amplitude.rows(), expected);
    EXPECT_EQ(h.phase.rows(), expected);
    EXPECT_EQ(h.offset.rows(), expected);
    EXPECT_EQ(h.offset.cols(), l.channels());
    EXPECT_DOUBLE_EQ(h.time[0], 0.0);
    for (Eigen::Index k = 1; k < h.time.size(); ++k) EXPECT_NEAR(h.time[k] - h.time[k - 1], interval, 1e-9);
    EXPECT_NEAR(l.time(), o.duration, 1e-9);
  }
}

TEST(Batch, NoHistoryWhenRecordIntervalIsZero) {
  const Recording rec = recording(2.0, 100.0);
  Learner l = two_channel_learner();
  BatchOptions o;
  o.duration = 2.0;
  o.record_interval = 0.0;
  History h;
  ASSERT_EQ(pcpg::integrate(l, rec.view(), o, &h), Result::Ok);
  EXPECT_EQ(h.time.size(), 0);
  EXPECT_EQ(h.frequency.size(), 0);
}

TEST(Batch, LearnsTheLoopedRecording) {
  const double w = 2.0 * pcpg::kPi * 0.8;
  const Recording rec = recording(2.5, 200.0, w);  // exactly two periods
  Learner l({1, 1}, {});
  Eigen::VectorXd start(2);
  start << 4.0, 4.5;
  ASSERT_EQ(l.set_frequencies(start), Result::Ok);
  const pcpg::Normalization n = pcpg::compute_normalization(rec.view());
  ASSERT_EQ(l.set_normalization(n.mean, n.scale), Result::Ok);
  BatchOptions o;
  o.duration = 150.0;
  o.record_interval = 1.0;
  std::string message;
  ASSERT_EQ(pcpg::integrate(l, rec.view(), o, nullptr, {}, &message), Result::Ok) << message;
  EXPECT_NEAR(l.frequency()[0], w, 2e-3 * w);
  EXPECT_NEAR(l.frequency()[1], w, 2e-3 * w);
}

TEST(Batch, Normalization) {
  Recording rec = recording(2.0, 500.0);
  for (size_t k = 1; k < rec.values.size(); k += 2) rec.values[k] = 3.0;  // channel 1 constant
  const pcpg::Normalization n = pcpg::compute_normalization(rec.view());
  EXPECT_NEAR(n.mean[0], 0.4, 1e-4);
  EXPECT_NEAR(n.scale[0], 0.3, 1e-3);  // sqrt(2) * standard deviation of 0.3 sin
  EXPECT_FALSE(n.constant[0]);
  EXPECT_TRUE(n.constant[1]);
  EXPECT_NEAR(n.mean[1], 3.0, 1e-12);
  EXPECT_DOUBLE_EQ(n.scale[1], 1.0);
}

TEST(Batch, InvalidSignalsAndOptionsSayWhy) {
  Learner l = two_channel_learner();
  BatchOptions o;
  o.duration = 1.0;
  std::string message;

  Recording rec = recording(2.0, 100.0);
  rec.times[10] = rec.times[9];
  EXPECT_EQ(pcpg::integrate(l, rec.view(), o, nullptr, {}, &message), Result::InvalidArgument);
  EXPECT_NE(message.find("sample 10"), std::string::npos) << message;

  rec = recording(2.0, 100.0);
  rec.values[2 * 7 + 1] = std::numeric_limits<double>::quiet_NaN();
  EXPECT_EQ(pcpg::integrate(l, rec.view(), o, nullptr, {}, &message), Result::NonFiniteInput);
  EXPECT_NE(message.find("sample 7, channel 1"), std::string::npos) << message;

  rec = recording(2.0, 100.0);
  SignalView one = rec.view();
  one.samples = 1;
  EXPECT_EQ(pcpg::integrate(l, one, o, nullptr, {}, &message), Result::SizeMismatch);

  SignalView wrong_channels = rec.view();
  wrong_channels.channels = 1;
  wrong_channels.samples = static_cast<int>(rec.times.size());
  EXPECT_EQ(pcpg::integrate(l, wrong_channels, o, nullptr, {}, &message), Result::SizeMismatch);
  EXPECT_NE(message.find("channels"), std::string::npos) << message;

  BatchOptions bad = o;
  bad.dt = 0.0;
  EXPECT_EQ(pcpg::integrate(l, rec.view(), bad, nullptr, {}, &message), Result::InvalidArgument);
  bad = o;
  bad.loop_start = 1.5;
  bad.loop_length = 1.0;
  EXPECT_EQ(pcpg::integrate(l, rec.view(), bad, nullptr, {}, &message), Result::InvalidArgument);
  EXPECT_NE(message.find("loop window"), std::string::npos) << message;
}

TEST(Batch, ProgressCanCancel) {
  const Recording rec = recording(2.0, 100.0);
  Learner l = two_channel_learner();
  BatchOptions o;
  o.duration = 10.0;
  o.progress_interval = 1.0;
  int calls = 0;
  std::string message;
  const Result r = pcpg::integrate(
      l, rec.view(), o, nullptr,
      [&](double done, double total) {
        ++calls;
        EXPECT_DOUBLE_EQ(total, 10.0);
        return done < 3.0;
      },
      &message);
  EXPECT_EQ(r, Result::Cancelled);
  EXPECT_EQ(calls, 3);
  EXPECT_NEAR(l.time(), 3.0, 1e-9);
}

}  // namespace

namespace {

TEST(Batch, SplineSlopesReproduceACubicOnAnIrregularGrid) {
  // Not-a-knot ends: the spline through samples of a cubic is that cubic, so its slopes are
  // the derivative at every sample, ends included, and interpolation is exact between them.
  auto f = [](double t) { return 0.5 - 1.2 * t + 0.7 * t * t - 0.3 * t * t * t; };
  auto df = [](double t) { return -1.2 + 1.4 * t - 0.9 * t * t; };
  Recording r;
  r.channels = 2;
  double t = -1.0;
  for (int k = 0; k < 12; ++k) {
    r.times.push_back(t);
    r.values.push_back(f(t));
    r.values.push_back(2.0 * f(t) + 1.0);
    t += 0.1 + 0.07 * (k % 3);  // three spacings
  }
  std::vector<double> slopes(r.values.size());
  SignalView s = r.view();
  pcpg::spline_slopes(s, slopes.data());
  for (size_t k = 0; k < r.times.size(); ++k) {
    EXPECT_NEAR(slopes[2 * k], df(r.times[k]), 1e-11) << k;
    EXPECT_NEAR(slopes[2 * k + 1], 2.0 * df(r.times[k]), 1e-11) << k;
  }
  s.slopes = slopes.data();
  int hint = 0;
  double out[2];
  for (double u = r.times.front(); u < r.times.back(); u += 0.013) {
    pcpg::interpolate(s, u, &hint, out);
    EXPECT_NEAR(out[0], f(u), 1e-11) << u;
    EXPECT_NEAR(out[1], 2.0 * f(u) + 1.0, 1e-11) << u;
  }
}

TEST(Batch, SplineInterpolationKeepsAHarmonicsAmplitude) {
  // At 8 samples a period, finite-difference slopes lose 0.45 % of a sinusoid's amplitude (the
  // teaching signal's high harmonics); the spline loses 0.06 %.
  const double w = 2.0 * pcpg::kPi;
  Recording r = recording(40.0, 8.0, w);
  std::vector<double> slopes(r.values.size());
  SignalView spline = r.view();
  pcpg::spline_slopes(spline, slopes.data());
  spline.slopes = slopes.data();
  const SignalView differences = r.view();
  auto amplitude = [&](const SignalView& s) {
    // Projection of channel 0 (0.4 + 0.3 sin w t) on sin w t over 30 whole periods, inside.
    int hint = 0;
    double out[2], sum = 0.0;
    const int n = 30 * 1000;
    for (int j = 0; j < n; ++j) {
      const double u = 5.0 + 30.0 * j / n;
      pcpg::interpolate(s, u, &hint, out);
      sum += (out[0] - 0.4) * std::sin(w * u);
    }
    return 2.0 * sum / n / 0.3;
  };
  EXPECT_NEAR(amplitude(differences), 1.0 - 0.0045, 2e-4);
  EXPECT_NEAR(amplitude(spline), 1.0 - 0.0006, 2e-4);
}

TEST(Batch, SplineSlopesOfFewSamplesAreFiniteDifferences) {
  Recording r;
  r.channels = 1;
  r.times = {0.0, 1.0, 3.0};
  r.values = {1.0, 2.0, 0.0};
  std::vector<double> slopes(3);
  pcpg::spline_slopes(r.view(), slopes.data());
  EXPECT_DOUBLE_EQ(slopes[0], 1.0);
  EXPECT_DOUBLE_EQ(slopes[1], -1.0 / 3.0);
  EXPECT_DOUBLE_EQ(slopes[2], -1.0);
}

}  // namespace
