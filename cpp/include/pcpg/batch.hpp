// Batch learning over a sampled demonstration, replayed as a loop.
#pragma once

#include <Eigen/Core>
#include <functional>
#include <string>

#include "pcpg/learner.hpp"
#include "pcpg/result.hpp"

namespace pcpg {

/// A sampled demonstration, not owned. times: (samples,), strictly increasing, seconds.
/// values: (samples, channels), row-major (the layout of a C-ordered NumPy array).
/// slopes: optional, same layout, d value / d t at every sample (see spline_slopes); without
/// them interpolate() takes finite-difference slopes.
struct SignalView {
  const double* times = nullptr;
  const double* values = nullptr;
  int samples = 0;
  int channels = 0;
  const double* slopes = nullptr;

  double value(int sample, int channel) const noexcept { return values[sample * channels + channel]; }
  double duration() const noexcept { return samples > 1 ? times[samples - 1] - times[0] : 0.0; }
};

/// Value of every channel at time t (seconds, absolute) by cubic Hermite interpolation, clamped
/// to the first and last sample: with the signal's slopes when it has them, else with
/// finite-difference slopes (Catmull-Rom on irregular grids). `hint` is the sample index to
/// start the search from (updated; 0 is always valid). Allocation-free.
void interpolate(const SignalView& signal, double t, int* hint, double* out) noexcept;

/// Slopes (samples x channels, row-major) of the interpolating cubic spline with not-a-knot
/// ends (C2; finite differences below 4 samples). Hermite interpolation with them is that
/// spline, which keeps a harmonic's amplitude far better than finite-difference slopes at few
/// samples a period (at 8 samples a period: 0.06 % lost instead of 0.45 %). integrate()
/// computes them once per call for a signal that has none.
void spline_slopes(const SignalView& signal, double* slopes);

/// Checks sizes, finiteness and strictly increasing times; fills message with what is wrong.
Result validate(const SignalView& signal, std::string* message);

/// Per-channel normalisation that maps a signal to zero mean and unit amplitude:
/// mean, and scale = sqrt(2) * standard deviation (the amplitude of a sinusoid of that
/// deviation). A constant channel gets scale 1 and is flagged in `constant`.
struct Normalization {
  Eigen::VectorXd mean, scale;
  Eigen::Array<bool, Eigen::Dynamic, 1> constant;
};
Normalization compute_normalization(const SignalView& signal);

struct BatchOptions {
  double duration = 100.0;        ///< simulated learning time (s)
  double dt = 1e-3;               ///< integration step (s)
  double record_interval = 0.1;   ///< history sampling interval (s); <= 0 records nothing
  double loop_start = 0.0;        ///< loop window start, relative to the first sample (s)
  double loop_length = 0.0;       ///< loop window length (s); <= 0: up to the last sample
  double progress_interval = 1.0; ///< simulated seconds between progress callbacks
  double time_offset = 0.0;       ///< simulated s already spent on this loop (where the replay resumes)
  /// Sampling hook (integrate's `sample` argument): called after every sample_interval of
  /// simulated time from sample_start on (both rounded to whole steps); <= 0: never.
  double sample_start = 0.0;
  double sample_interval = 0.0;
};

/// Learner state sampled every record_interval of simulated time. frequency (rad/s), amplitude
/// (a_i times the channel scale: raw units), phase offset (rad): (records, oscillators);
/// offset (raw units): (records, channels).
struct History {
  Eigen::VectorXd time;
  Eigen::MatrixXd frequency, amplitude, phase, offset;
};

/// Called with (simulated seconds done, total); return false to cancel.
using ProgressFunction = std::function<bool(double, double)>;

/// Called with the index of the sample (0, 1, ...) when the integration reaches it; the learner
/// can be read there (BatchOptions::sample_start, sample_interval).
using SampleFunction = std::function<void(long)>;

/// Integrates the learner over the demonstration replayed as a loop for options.duration
/// simulated seconds, with the teaching value interpolated at the integration rate (and at the
/// half steps for RK4) by the demonstration's cubic spline (its slopes from the signal, or
/// computed once per call). The learner continues from its current state. Memory is bounded by
/// the history (records x oscillators) and the slopes (samples x channels), never by the number
/// of steps. `sample`, when given, is called at the sampling instants of the options.
Result integrate(Learner& learner, const SignalView& signal, const BatchOptions& options,
                 History* history = nullptr, const ProgressFunction& progress = {},
                 std::string* message = nullptr, const SampleFunction& sample = {});

}  // namespace pcpg
