// Learner: convergence on a sinusoid, error results, and that a rejected step changes nothing.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>

#include "pcpg/learner.hpp"
#include "pcpg/math.hpp"

namespace {

using pcpg::Integrator;
using pcpg::Learner;
using pcpg::LearnerOptions;
using pcpg::Result;

Eigen::VectorXd vec(std::initializer_list<double> values) {
  Eigen::VectorXd v(static_cast<Eigen::Index>(values.size()));
  Eigen::Index i = 0;
  for (double x : values) v[i++] = x;
  return v;
}

struct Snapshot {
  Eigen::VectorXd x, y, w, a, p, c, out;
  double time;
  explicit Snapshot(const Learner& l)
      : x(l.x()), y(l.y()), w(l.frequency()), a(l.amplitude()), p(l.phase_offset()), c(l.offset()),
        out(l.output()), time(l.time()) {}
  // Bitwise equality: a rejected step must not touch the state at all.
  bool operator==(const Snapshot& o) const {
    return x == o.x && y == o.y && w == o.w && a == o.a && p == o.p && c == o.c && out == o.out &&
           time == o.time;
  }
};

/// Learns P(t) = offset + amplitude sin(w t) from the start frequency w_start.
Learner learn_sinusoid(Integrator integrator, double w, double w_start, double amplitude, double offset,
                       double seconds, double dt = 1e-3) {
  LearnerOptions options;
  options.integrator = integrator;
  Learner l({1}, options);
  EXPECT_EQ(l.set_frequencies(vec({w_start})), Result::Ok);
  // The teaching signal is normalised as the batch learner does: (raw - mean) / scale.
  EXPECT_EQ(l.set_normalization(vec({offset}), vec({amplitude})), Result::Ok);
  Eigen::VectorXd teach(1);
  const long steps = std::lround(seconds / dt);
  for (long k = 0; k < steps; ++k) {
    teach[0] = offset + amplitude * std::sin(w * static_cast<double>(k) * dt);
    EXPECT_EQ(l.step(teach, dt), Result::Ok);
  }
  return l;
}

TEST(Learner, SingleSinusoidConvergesEuler) {
  const Learner l = learn_sinusoid(Integrator::Euler, 10.0, 8.0, 0.3, 0.5, 80.0);
  EXPECT_NEAR(l.frequency()[0], 10.0, 1e-3);
  EXPECT_NEAR(l.amplitude()[0], 1.0, 1e-2);  // normalised units: the raw amplitude / scale
  EXPECT_NEAR(l.offset()[0], 0.0, 1e-3);
  EXPECT_NEAR(l.time(), 80.0, 1e-6);
}

TEST(Learner, SingleSinusoidConvergesRK4) {
  const Learner l = learn_sinusoid(Integrator::RK4, 10.0, 8.0, 2.0, -1.0, 80.0);
  EXPECT_NEAR(l.frequency()[0], 10.0, 1e-4);
  EXPECT_NEAR(l.amplitude()[0], 1.0, 1e-3);
}

TEST(Learner, HeldFrequenciesStayWhileThePhaseAndAmplitudeLearn) {
  // A sinusoid at the oscillator's own frequency but a quarter period out of phase: held, the
  // frequency does not move by one bit, while eps F in x' pulls the phase in and a learns the
  // amplitude; adapting, the same start moves the frequency on the way.
  for (bool adapt : {false, true}) {
    LearnerOptions options;
    options.integrator = Integrator::RK4;
    options.adapt_frequency = adapt;
    Learner l({1}, options);
    ASSERT_EQ(l.set_frequencies(vec({10.0})), Result::Ok);
    Eigen::VectorXd teach(1);
    const double dt = 1e-3;
    double largest_change = 0.0;
    for (long k = 0; k < 60000; ++k) {
      teach[0] = std::cos(10.0 * static_cast<double>(k) * dt);
      ASSERT_EQ(l.step(teach, dt), Result::Ok);
      largest_change = std::max(largest_change, std::abs(l.frequency()[0] - 10.0));
    }
    EXPECT_NEAR(l.amplitude()[0], 1.0, 1e-2) << adapt;
    // locked: the output follows the teaching signal
    EXPECT_NEAR(l.output()[0], std::cos(10.0 * 60.0), 2e-2) << adapt;
    if (adapt) EXPECT_GT(largest_change, 1e-2);
    else EXPECT_EQ(l.frequency()[0], 10.0);
  }
}

TEST(Learner, OutputIsTheLearnedSignalInRawUnits) {
  const double w = 10.0, amplitude = 0.3, offset = 0.5, seconds = 80.0;
  const Learner l = learn_sinusoid(Integrator::RK4, w, 8.0, amplitude, offset, seconds);
  // Q = mean + scale (c + a x); once converged it tracks the teaching signal.
  const double expected = offset + amplitude * std::sin(w * seconds);
  EXPECT_NEAR(l.output()[0], expected, 1e-2 * amplitude);
  const double q = l.normalization_mean()[0] + l.normalization_scale()[0] * (l.offset()[0] + l.amplitude()[0] * l.x()[0]);
  EXPECT_DOUBLE_EQ(l.output()[0], q);
}

TEST(Learner, NonFiniteInputIsRejectedAndStateUnchanged) {
  for (Integrator integrator : {Integrator::Euler, Integrator::RK4}) {
    LearnerOptions options;
    options.integrator = integrator;
    Learner l({2, 1}, options);
    ASSERT_EQ(l.set_frequencies(vec({5.0, 10.0, 5.0})), Result::Ok);
    for (int k = 0; k < 100; ++k) ASSERT_EQ(l.step(vec({std::sin(0.01 * k), 0.2}), 1e-3), Result::Ok);
    const Snapshot before(l);
    const double nan = std::numeric_limits<double>::quiet_NaN();
    const double inf = std::numeric_limits<double>::infinity();
    EXPECT_EQ(l.step(vec({nan, 0.0}), 1e-3), Result::NonFiniteInput);
    EXPECT_EQ(l.step(vec({0.0, inf}), 1e-3), Result::NonFiniteInput);
    EXPECT_EQ(l.step(vec({-inf, 0.0}), 1e-3), Result::NonFiniteInput);
    // Only RK4 reads the mid and end values; a NaN there is rejected the same way.
    const double good[2] = {0.1, 0.2}, bad[2] = {0.1, nan};
    const Result mid = l.step(good, bad, good, 1e-3);
    EXPECT_EQ(mid, integrator == Integrator::RK4 ? Result::NonFiniteInput : Result::Ok);
    if (integrator == Integrator::RK4) {
      EXPECT_TRUE(Snapshot(l) == before);
    } else {
      EXPECT_FALSE(Snapshot(l) == before);  // Euler used only the (good) start values
    }
  }
}

TEST(Learner, RejectsInvalidStepsWithoutChangingState) {
  Learner l({1});
  ASSERT_EQ(l.set_frequencies(vec({100.0})), Result::Ok);
  ASSERT_EQ(l.step(vec({0.5}), 1e-3), Result::Ok);
  const Snapshot before(l);
  // |w| dt > kMaxPhaseStep: 100 rad/s * 0.01 s = 1 rad per step.
  EXPECT_EQ(l.step(vec({0.5}), 0.01), Result::InvalidArgument);
  EXPECT_EQ(l.step(vec({0.5}), Learner::kMaxPhaseStep / 100.0 * 1.01), Result::InvalidArgument);
  EXPECT_EQ(l.step(vec({0.5}), 0.0), Result::InvalidArgument);
  EXPECT_EQ(l.step(vec({0.5}), -1e-3), Result::InvalidArgument);
  EXPECT_EQ(l.step(vec({0.5}), std::numeric_limits<double>::quiet_NaN()), Result::InvalidArgument);
  EXPECT_EQ(l.step(vec({0.5}), std::numeric_limits<double>::infinity()), Result::InvalidArgument);
  EXPECT_EQ(l.step(vec({0.5, 0.5}), 1e-3), Result::SizeMismatch);
  EXPECT_TRUE(Snapshot(l) == before);
  EXPECT_EQ(l.step(vec({0.5}), Learner::kMaxPhaseStep / 100.0 * 0.99), Result::Ok);
}

TEST(Learner, DivergedStepIsUndone) {
  Learner l({1});
  ASSERT_EQ(l.set_frequencies(vec({5.0})), Result::Ok);
  const Eigen::VectorXd huge = vec({1e300});
  Result r = Result::Ok;
  int steps = 0;
  Snapshot before(l);
  while (r == Result::Ok && steps < 20) {
    before = Snapshot(l);
    r = l.step(huge, 1e-3);
    ++steps;
  }
  ASSERT_EQ(r, Result::Diverged);
  EXPECT_TRUE(Snapshot(l) == before);
}

TEST(Learner, ResetReturnsToTheStartState) {
  Learner l({2, 2});
  ASSERT_EQ(l.set_state(vec({0.5, 1.0, 0.0, 1.0}), vec({0.5, 0.0, 1.0, 0.0}), vec({6.0, 12.0, 6.0, 18.0}),
                        vec({0.1, 0.2, 0.3, 0.4}), vec({0.0, 0.5, -0.5, 4.0}), vec({0.1, -0.1})),
            Result::Ok);
  const Snapshot start(l);
  EXPECT_EQ(l.phase_offset()[0], 0.0);  // the reference has no phase offset
  EXPECT_NEAR(l.phase_offset()[3], pcpg::wrap_pi(4.0), 1e-15);
  for (int k = 0; k < 500; ++k) ASSERT_EQ(l.step(vec({std::sin(0.006 * k), std::cos(0.006 * k)}), 1e-3), Result::Ok);
  EXPECT_FALSE(Snapshot(l) == start);
  l.reset();
  EXPECT_TRUE(Snapshot(l) == start);
}

TEST(Learner, SettersValidateTheirArguments) {
  Learner l({2});
  const double nan = std::numeric_limits<double>::quiet_NaN();
  EXPECT_EQ(l.set_frequencies(vec({1.0})), Result::SizeMismatch);
  EXPECT_EQ(l.set_frequencies(vec({1.0, nan})), Result::NonFiniteInput);
  EXPECT_EQ(l.set_frequencies(vec({1.0, -2.0})), Result::InvalidArgument);
  EXPECT_EQ(l.set_frequencies(vec({1.0, 0.0})), Result::InvalidArgument);
  EXPECT_EQ(l.set_normalization(vec({0.0}), vec({0.0})), Result::InvalidArgument);
  EXPECT_EQ(l.set_normalization(vec({0.0, 1.0}), vec({1.0})), Result::SizeMismatch);
  EXPECT_EQ(l.set_normalization(vec({nan}), vec({1.0})), Result::NonFiniteInput);
  EXPECT_EQ(l.set_state(vec({1, 1}), vec({0, 0}), vec({1, 2}), vec({0, 0}), vec({0, 0}), vec({0, 0})),
            Result::SizeMismatch);
  EXPECT_EQ(l.set_state(vec({1, 1}), vec({0, nan}), vec({1, 2}), vec({0, 0}), vec({0, 0}), vec({0})),
            Result::NonFiniteInput);
}

TEST(Learner, ConstructorRejectsBadConfigurations) {
  EXPECT_THROW(Learner({}), std::invalid_argument);
  EXPECT_THROW(Learner({0, 2}), std::invalid_argument);  // the reference channel 0 is empty
  EXPECT_THROW(Learner({2, -1}), std::invalid_argument);
  LearnerOptions options;
  options.reference_channel = 2;
  EXPECT_THROW(Learner({1, 1}, options), std::invalid_argument);
  options.reference_channel = 1;
  EXPECT_NO_THROW(Learner({0, 1}, options));
  LearnerOptions bad_gain;
  bad_gain.gains.epsilon = -1.0;
  EXPECT_THROW(Learner({1}, bad_gain), std::invalid_argument);
  bad_gain.gains.epsilon = 0.9;
  bad_gain.gains.mu = 0.0;
  EXPECT_THROW(Learner({1}, bad_gain), std::invalid_argument);
}

TEST(Learner, LayoutOfChannels) {
  LearnerOptions options;
  options.reference_channel = 1;
  Learner l({2, 3, 0}, options);
  EXPECT_EQ(l.channels(), 3);
  EXPECT_EQ(l.oscillators(), 5);
  EXPECT_EQ(l.channel_begin(1), 2);
  EXPECT_EQ(l.channel_size(1), 3);
  EXPECT_EQ(l.channel_size(2), 0);
  EXPECT_EQ(l.channel_of(4), 1);
  EXPECT_EQ(l.reference_index(), 2);
}

}  // namespace
