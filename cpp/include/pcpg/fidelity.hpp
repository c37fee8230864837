// How faithfully a pattern moves like the person, cycle by cycle: the recording is cut into its
// own cycles as gait analysis cuts a walk into strides, each cycle is time-normalised, and each
// is compared with the pattern's cycle (docs/methods.md, "Cycle-by-cycle fidelity").
//
// Why not one fold: cycle_error against the recording folded at one fixed period (the waveform
// error) averages cycles that a person's drifting tempo has displaced against each other, so the
// reference cycle is smeared and shrunk, and a pattern that copies the smear scores better than
// one that keeps the person's amplitude. Here every cycle keeps its own time scale and shift.
//
// The method:
//  1. The recording (its last max_cycles pattern periods at most) is read on a uniform grid of
//     T / (4 steps_per_period) (T the pattern's period) through its interpolating spline.
//  2. Cycle boundaries are placed by dynamic programming over candidate times T / steps_per_period
//     apart: every cycle lasts [min_cycle, max_cycle] T; the cost of a cycle is the squared
//     difference between the recording over it, time-normalised onto `bins` phases
//     (u = (i + 0.5) / bins), and the pattern's cycle at the phases 2 pi u (one phase origin for
//     all joints, so their relative phases count), summed over the judged joints; the first
//     boundary lies within the first period of the window and the last within its last. The
//     boundaries minimise the mean cost per cycle (Dinkelbach's iteration of the DP: a plain sum
//     would prefer fewer, longer cycles). A first pass allows ends within max_cycle T; the second
//     within the person's mean period the first found, so that no whole cycle is left out.
//  3. The boundaries are refined off the grid: one common shift within a grid step, then every
//     boundary in turn within a grid step of its place (three sweeps, golden section).
//  4. Each cycle k is read from the recording's spline at the normalised phases: X_k (bins x C).
//
// The figures: a joint is judged when it moves (variance over the window above
// 1e-12 max(1, max |x|)^2), and sigma_c^2 is the variance of its cycle samples around their mean.
//   error      = sqrt(sum_c mean_{k,i} (X_k - P)^2 / sum_c sigma_c^2)   (the judged joints)
//   variation  = sqrt(sum_c sum_{k,i} (X_k - Xbar)^2 / ((N - 1) bins) / sum_c sigma_c^2)
// with P the pattern's cycle and Xbar the mean aligned cycle: each joint counts by how much it
// moves, in the signals' own units, as in cycle_error without weights. Because
//   error^2 = (N - 1) / N variation^2 + sum_c mean_i (Xbar_c - P_c)^2 / sum_c sigma_c^2,
// no single cycle scores below sqrt((N - 1) / N) variation: the person's cycle-to-cycle variation
// is the floor, and a pattern as good as the person's own average cycle has
// ratio = error / variation near 1 (the boundaries are fitted to the pattern, so this holds for
// the alignment found, not for any other).
//
// Cost: the table of candidate cycles is (window / T) * steps_per_period * (max_cycle -
// min_cycle) * steps_per_period * bins * judged joints; for 200 cycles of 26 joints, about 1.5 s.
#pragma once

#include <Eigen/Core>
#include <limits>
#include <string>
#include <vector>

#include "pcpg/batch.hpp"
#include "pcpg/math.hpp"
#include "pcpg/pattern.hpp"
#include "pcpg/result.hpp"

namespace pcpg {

/// How cycle_fidelity cuts and judges (the thresholds the project judges patterns by; Python
/// reads its constants from these defaults). Amplitudes are in the signals' units: the defaults
/// are for joint angles in rad.
struct FidelityOptions {
  int bins = 64;                 ///< phases of a time-normalised cycle (>= 4)
  int steps_per_period = 48;     ///< candidate cycle boundaries per pattern period (>= 8)
  double min_cycle = 0.67;       ///< shortest cycle, in pattern periods (in (0, 1])
  double max_cycle = 1.5;        ///< longest cycle, in pattern periods (>= 1)
  /// At most the last max_cycles pattern periods of the recording are judged (bounds the work).
  int max_cycles = 200;
  /// ratio = error / max(variation, variation_floor): a person steadier than this (a generated
  /// signal) is judged against the measure's own resolution, not against 0.
  double variation_floor = 0.01;
  /// A joint whose person_amplitude is below this is still in the person (5 deg).
  double still_amplitude = 5.0 * kPi / 180.0;
  /// A moving joint carries the rhythm when its autocorrelation one mean period later reaches this.
  double min_periodicity = 0.4;
  double lost_ratio = 0.75;       ///< a carrier whose amplitude_ratio is below this is lost ...
  double overshoot_ratio = 1.33;  ///< ... above this overshoots
  /// A still joint is invented when the pattern moves it by still_amplitude at least and by more
  /// than this times the person's peak-to-peak.
  double invented_factor = 2.0;
  /// Faithful: no joint lost, overshooting or invented and, with ratio_cycles cycles or more,
  /// ratio <= max_ratio.
  double max_ratio = 1.5;
  int ratio_cycles = 3;
};

/// What cycle_fidelity found. Per-channel vectors have the recording's C channels.
struct CycleFidelity {
  int cycles = 0;                   ///< N, the recording's cycles judged
  std::vector<double> boundaries;   ///< N + 1 cycle starts and the last end (s, the recording's times)
  double period = 0.0;              ///< the person's mean period, (last - first boundary) / N (s)
  /// Largest distance of a cycle start from a steady beat at `period` (best offset), rad.
  double drift = 0.0;
  double error = 0.0;               ///< see the header comment; 0 perfect, about 1 unrelated
  /// The person's cycles against their mean aligned cycle, normalised as the error (NaN for N < 2).
  double variation = std::numeric_limits<double>::quiet_NaN();
  /// error / max(variation, variation_floor) (NaN for N < 2).
  double ratio = std::numeric_limits<double>::quiet_NaN();
  /// Per cycle: sqrt(sum_c mean_i (X_k - P)^2 / sum_c sigma_c^2), (N).
  std::vector<double> cycle_errors;
  /// Per channel: RMS(X - P) / sigma_c over the cycles; NaN for a joint not judged (constant).
  std::vector<double> channel_error;
  /// Per channel: like channel_error, of the person's cycles against their mean (NaN for N < 2).
  std::vector<double> channel_variation;
  /// Per channel: RMS(X - P) over every cycle and phase, in the signals' own units.
  std::vector<double> channel_rms;
  /// The peak-to-peak of the person's mean aligned cycle (person_cycle): aligned cycle by cycle,
  /// so neither a drifting tempo nor the recording's noise (which a single cycle's peak-to-peak
  /// holds) biases it.
  std::vector<double> person_amplitude;
  std::vector<double> pattern_amplitude;  ///< the pattern cycle's peak-to-peak (the same phases)
  std::vector<double> amplitude_ratio;    ///< pattern / person; NaN for a still joint
  /// The pattern's channel relative to the person's mean aligned cycle (rad in (-pi, pi]; > 0: the
  /// pattern is late), from the peak of their circular cross-correlation refined by a parabola;
  /// NaN for a still joint or a pattern channel that does not move.
  std::vector<double> phase_lag;
  /// Each joint's normalised autocorrelation one mean period later, over the judged window
  /// (0 for a constant joint, NaN when the window holds no overlap at that lag).
  std::vector<double> periodicity;
  std::vector<int> carriers;   ///< person_amplitude >= still_amplitude and periodicity >= min_periodicity
  std::vector<int> lost;       ///< carriers with amplitude_ratio < lost_ratio
  std::vector<int> overshoot;  ///< carriers with amplitude_ratio > overshoot_ratio
  std::vector<int> invented;   ///< still joints the pattern moves (see FidelityOptions)
  bool faithful = false;       ///< see FidelityOptions::max_ratio
  Eigen::MatrixXd person_cycle;   ///< the mean aligned cycle Xbar (bins x C)
  Eigen::MatrixXd pattern_cycle;  ///< the pattern's cycle P at the phases 2 pi (i + 0.5) / bins (bins x C)
};

/// Judges `pattern` (its channels are the signal's, in order) against a recording cycle by cycle
/// (see the header comment). Allocates (the grid, a table of every candidate cycle's cost);
/// not for a real-time loop. Results: SizeMismatch when the channels differ; TooShort when the
/// recording holds less than one pattern period; NoRhythm when every channel is constant;
/// InvalidArgument for options out of range; what validate() says of an invalid signal. The
/// message says what.
Result cycle_fidelity(const Pattern& pattern, const SignalView& signal, const FidelityOptions& options,
                      CycleFidelity* out, std::string* message = nullptr);

}  // namespace pcpg
