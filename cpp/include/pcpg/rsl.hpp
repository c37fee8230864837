// Repeated suggestion learning (RSL): rounds of suggest -> learn -> assess -> re-suggest around
// the oscillator pools of pcpg::Learner (DESIGN.md, "Repeated suggestion learning").
//
// Before round 0 the recording's own period is estimated from its autocorrelation
// (pcpg/metrics.hpp): it decides whether there is a rhythm to learn (at least two periods, a
// clear repetition, a share of the motion) and which joints carry it, and round 0 starts every
// moving channel at the harmonics of that estimate, replaying a whole number of its periods.
// After each round the learned oscillators are assessed: those that converged to
// one frequency are merged, those with negligible amplitude pruned, and the fundamental w_f is
// identified as the largest frequency in the band of which every kept component (energy
// weighted) is an integer multiple; its candidates are the kept frequencies, their integer
// fractions and their pairwise differences. The frozen pattern of the round is compared with the
// demonstration over the loop window. The next round keeps the survivors (warm start, snapped to
// k w_f), makes the strongest k = 1 component the reference (or adds a reference at w_f with zero
// amplitude when the fundamental is missing), and adds oscillators at harmonics and at
// non-harmonic frequencies where the residual still holds energy, each started from the
// residual's own amplitude and phase. Once w_f is known the demonstration is replayed over a
// window of a whole number of periods, placed where the seam is smallest. The loop stops when the
// error is under tolerance with a stable fundamental and nothing left to add, or when the round
// or oscillator budget is spent; the best round's pattern is returned.
#pragma once

#include <Eigen/Core>
#include <functional>
#include <limits>
#include <memory>
#include <string>
#include <vector>

#include "pcpg/batch.hpp"
#include "pcpg/learner.hpp"
#include "pcpg/metrics.hpp"
#include "pcpg/pattern.hpp"
#include "pcpg/result.hpp"

namespace pcpg {

struct RslOptions {
  double band_low = 2.0 * 3.14159265358979323846 * 0.2;   ///< lowest fundamental (rad/s)
  double band_high = 2.0 * 3.14159265358979323846 * 5.0;  ///< highest fundamental (rad/s)
  /// Highest harmonic frequency (rad/s); <= 0: min(12 w_f, a quarter of the sampling rate).
  double harmonic_ceiling = 0.0;
  int initial_oscillators = 8;   ///< per channel in round 0
  int max_oscillators = 16;      ///< per channel
  int max_rounds = 6;
  double tolerance = 0.05;       ///< waveform error (RMS / std) under which the loop may stop
  double first_round_time = 0.0; ///< simulated s of round 0; <= 0: 30 periods of band_low
  double round_periods = 100.0;  ///< length of later rounds in estimated periods
  double min_round_time = 20.0;  ///< s
  double max_round_time = 200.0; ///< s
  double first_round_epsilon = 2.0;  ///< faster frequency adaptation until the fundamental settles
  /// tau of the rounds (replaces gains.tau). The pattern's phases are read off the oscillator
  /// states against one time base at the end of each round, so no coupling is needed for them;
  /// a coupling to a reference that is not yet the true fundamental entrains the harmonics to
  /// wrong multiples of it (seen as a 2-3 % frequency error at a missing 0.3 Hz fundamental).
  double phase_coupling = 0.0;
  double dt = 1e-3;
  /// RK4 by default: at dt = 1 ms Euler's phase error detunes weak high harmonics by ~1e-4
  /// (|w| dt ~ 0.1), and a detuned oscillator locks with a phase lag (a six-harmonic signal:
  /// waveform error 0.028 against 0.002); Euler runs about three times faster.
  Integrator integrator = Integrator::RK4;
  /// With `integrator` Euler: a round whose fastest oscillator turns more than this (rad) per
  /// step integrates with RK4 all the same. Infinity (the default): never.
  double rk4_above_phase_step = std::numeric_limits<double>::infinity();
  LearningGains gains{};
  double prune_amplitude = 0.02;     ///< in units of the channel's amplitude (normalised)
  double merge_tolerance = 0.02;     ///< relative frequency difference to merge
  double integer_tolerance = 0.03;   ///< |w / w_f - k| <= integer_tolerance * k
  double residual_threshold = 0.03;  ///< residual amplitude (normalised) worth an oscillator
  double min_periodicity = 0.3;      ///< below: no periodic component
  /// The recording's own estimate of its period (pcpg/metrics.hpp) must repeat at least this
  /// well (combined autocorrelation over the joints that carry it) ...
  double min_strength = 0.25;
  /// ... and hold at least this share of the motion, or there is no rhythm to learn.
  double min_share = 0.05;
  /// A fundamental that fits the replayed loop within this many periods of a whole number n is
  /// taken as n periods of the loop exactly (the loop's mean tempo rather than the local one at
  /// the end of the round).
  double loop_snap = 0.2;
  /// From round 1 the pattern is read over whole passes of the loop lasting at least this long
  /// (simulated s; at most half the round).
  double min_read_time = 10.0;
  int reference_channel = -1;        ///< -1: chosen from the data
  unsigned seed = 0;                 ///< start phases of the round-0 oscillators
  double record_interval = 0.1;      ///< history record interval (s); <= 0 none
};

/// What one round did.
struct RslRound {
  int index = 0;
  double start_time = 0.0;   ///< simulated s before the round
  double duration = 0.0;     ///< simulated s of the round
  double loop_start = 0.0, loop_length = 0.0;  ///< replayed window (s from the first sample)
  double epsilon = 0.0;
  Integrator integrator = Integrator::Euler;  ///< the round's integrator
  int reference_channel = 0;
  std::vector<std::vector<double>> start_frequencies;  ///< per channel, rad/s
  std::vector<std::vector<double>> frequencies;        ///< per channel after merging and pruning
  std::vector<std::vector<double>> amplitudes;         ///< per channel (channel units)
  std::vector<std::vector<int>> harmonics;             ///< per channel; 0 = not a multiple of w_f
  double fundamental = 0.0;  ///< rad/s, 0 when none was found
  double error = 1.0;        ///< waveform error of the round's frozen pattern (RMS / std)
  /// The same against the mean of every period of the loop rather than the last five: less noise
  /// in the reference; it chooses the kept round when the beat is steady (or resampled).
  double loop_error = 1.0;
  std::vector<double> channel_error;
  double tempo_deviation = 0.0;  ///< largest phase (rad) of the tracked beat off a steady one
  bool tempo_warped = false;     ///< learned a copy of the demonstration at its mean tempo
  std::string decision;      ///< why another round followed, or why the loop stopped
  History history;           ///< decimated learner state of the round
  std::vector<int> history_channel;  ///< channel of each history column
};

struct RslResult {
  std::shared_ptr<const Pattern> pattern;
  std::vector<RslRound> rounds;
  int best_round = 0;
  double simulated_time = 0.0;
  double periodicity = 0.0;  ///< similarity of the demonstration with itself one period later
  PeriodEstimate estimate;   ///< the recording's own period estimate that started round 0
};

/// Called with (round, simulated s of the round done, the round's total, simulated s overall);
/// return false to cancel.
using RslProgress = std::function<bool(int, double, double, double)>;

/// Runs repeated suggestion learning on a demonstration. names: one per channel.
/// Results: Ok, or NoRhythm / TooShort / InvalidArgument / NonFiniteInput / Cancelled with a
/// message saying why.
Result learn_rsl(const SignalView& signal, const std::vector<std::string>& names, const RslOptions& options,
                 RslResult* result, const RslProgress& progress = {}, std::string* message = nullptr,
                 const std::string& provenance = "{}");

}  // namespace pcpg
