// Measures of a demonstration that the learner, the baselines, the loaders and the benchmarks
// share: the period of its rhythm, read from the recording itself.
//
// How clearly a channel repeats at a lag L (its "repeat quality") is its autocorrelation r(L),
// clamped to [0, 1], times the rise of r from its lowest value at shorter lags up to L, clamped to
// [0, 1]: a rhythm dips between 0 and its period and rises again (from -1 to 1 for a sine), while
// a slow drift or a random walk, smooth enough to correlate highly at any short lag, never rises.
//
// The period comes from the autocorrelation of the recording on a uniform grid, not from the
// spectrum of the recording replayed as a loop: a loop of length D has spectral lines at
// multiples of 1/D that a short recording's rhythm cannot outweigh, and an oscillator started
// from the band locks onto them (docs/design.md, "Real recordings"). Every moving channel contributes
// its own normalised autocorrelation r_c(L), weighted by its share of the motion times the square
// of its own periodicity (the best repeat quality of its peaks in the band): a joint that carries the
// rhythm votes, a joint that only drifts or jumps does not veto it, and a joint that barely moves
// cannot outvote the ones that do. The period is the first peak of the combined autocorrelation
// that reaches `near_highest` of the highest one (a multiple of the period repeats as well as the
// period; a signal without energy at its fundamental still peaks at its true period), refined by
// a parabola through the peak and its neighbours, then by the frequency whose least-squares
// Fourier fit of the whole recording leaves the smallest residual (within refine_range).
#pragma once

#include <string>
#include <vector>

#include "pcpg/batch.hpp"
#include "pcpg/fidelity.hpp"  // cycle_fidelity: the cycle-by-cycle measure
#include "pcpg/pattern.hpp"
#include "pcpg/result.hpp"

namespace pcpg {

struct PeriodOptions {
  double band_low = 2.0 * 3.14159265358979323846 * 0.15;  ///< lowest fundamental (rad/s)
  double band_high = 2.0 * 3.14159265358979323846 * 5.0;  ///< highest fundamental (rad/s)
  /// A peak counts when it rises this far above the lowest value of the autocorrelation at
  /// shorter lags: the slow decay of a smooth, slow motion is not a repetition.
  double min_prominence = 0.25;
  /// The period is the first peak at least this fraction of the highest (else a multiple of it).
  double near_highest = 0.85;
  /// Lags up to half the recording are examined for the period (two periods at least); when no
  /// repetition is found there, lags up to this fraction of the recording are examined to tell a
  /// rhythm too slow for the recording from no rhythm at all.
  double max_lag_fraction = 0.75;
  /// The grid: at most this many points per period of band_high (and never finer than the
  /// recording's own mean sampling interval).
  double points_per_fastest_period = 16.0;
  /// The autocorrelation's period is refined by least squares within this fraction of it
  /// (0: not refined) ...
  double refine_range = 0.03;
  /// ... with a Fourier fit of this many harmonics (fewer when the grid cannot hold them).
  int fit_harmonics = 10;
  /// A channel "carries" the rhythm when its channel_weight is at least this.
  double carrier_weight = 0.25;
};

/// What estimate_period found. A period is reported whenever the combined autocorrelation has a
/// prominent peak in the band; whether that is a usable rhythm is for the caller to judge from
/// `strength`, `share` and `cycles`.
struct PeriodEstimate {
  bool found = false;
  double period = 0.0;    ///< s
  double strength = 0.0;  ///< combined autocorrelation at the period, in [-1, 1]: 1 repeats exactly
  /// Share of the motion that repeats at the period, in [0, 1]: the channels' repeat qualities at
  /// the period, weighted by their variance.
  double share = 0.0;
  double cycles = 0.0;    ///< periods the recording holds (duration / period)
  double duration = 0.0;  ///< s
  /// Per channel: its own autocorrelation at the period (0 for a constant channel).
  std::vector<double> channel_periodicity;
  /// Per channel: share of the motion times its repeat quality at the period squared, largest = 1;
  /// how much the channel carries the rhythm (0 for constant channels or without a period).
  std::vector<double> channel_weight;
  /// The channels that carry the rhythm (channel_weight >= carrier_weight), strongest first.
  std::vector<int> carriers;
  /// The combined autocorrelation on the grid: lag_step s apart from lag 0, up to the longest lag
  /// examined. Also when nothing repeats (the joints then weighted by their motion alone); empty
  /// only when the signal is invalid, constant, or too short for the band.
  std::vector<double> acf;
  double lag_step = 0.0;  ///< s
  /// Why nothing was found (empty when found).
  std::string reason;
};

/// The period of the common rhythm of the channels of `signal` (see the header comment).
/// Allocates; not for a real-time loop. Invalid options or a signal that validate() refuses give
/// found = false with the reason.
PeriodEstimate estimate_period(const SignalView& signal, const PeriodOptions& options = {});

/// How far a signal on a uniform grid is from repeating itself `lag` samples later, sample by
/// sample: e(t) = sum_c weight_c (x_c(t + lag) - x_c(t))^2 / (2 sum_c weight_c variance_c) for
/// t = 0 .. samples - lag - 1 (channels with weight 0 are skipped). About 0 in a steady rhythm at
/// that lag, about 1 for unrelated motion of the given variances. Its mean over a whole signal,
/// with the signal's own variances, is 1 - the learner's periodicity of it; the loader averages
/// it over a sliding period to find where a recording is rhythmic. `values`: samples x channels,
/// sample-major. Empty when lag is not in [1, samples) or sum_c weight_c variance_c <= 0.
std::vector<double> repeat_error(const double* values, int samples, int channels, int lag, const double* weight,
                                 const double* variance);

/// What cycle_error found.
struct CycleFit {
  /// sqrt(sum_c w_c e_c^2 / sum_c w_c) over the judged channels (moving, w_c > 0); 0 when none is.
  double error = 0.0;
  /// The best shift (rad of the pattern's phase): reference bin i is compared with the pattern at
  /// 2 pi (i + 0.5) / bins + shift.
  double shift = 0.0;
  /// Per reference column: e_c = RMS(pattern - reference) / RMS deviation of the reference, at
  /// the best shift; 0 for a column that is not judged (constant, or weight 0).
  std::vector<double> channel_error;
};

/// Points of the grid of shifts per bin of the reference (cycle_error).
constexpr int kCycleShiftsPerBin = 4;

/// One cycle of `pattern` against a reference cycle, at the best circular shift: the waveform
/// error (docs/design.md, "Measuring how well a pattern was learned") that the learner scores its
/// rounds by and pcpg.metrics.waveform_error judges every method by.
///
/// `reference` (bins x K, bins >= 4) holds the reference at the phases 2 pi (i + 0.5) / bins,
/// i = 0 .. bins - 1 of one period, in the pattern's units, column k for the pattern's channel
/// channels[k]. One shift for all channels (so their relative phases count) minimises
/// cost(s) = sum_k w_k err2_k(s) / var_k, where err2_k is the mean squared difference of the
/// pattern at 2 pi (i + 0.5) / bins + s from the reference and var_k the reference's own
/// variance over the cycle; it is found on a grid of kCycleShiftsPerBin * bins shifts and refined
/// by golden section between the neighbours of the best. Each channel's error is
/// e_k = sqrt(err2_k / var_k) and the error sqrt(sum_k w_k e_k^2 / sum_k w_k): without `weight`
/// (empty) w_k = var_k, which gives sqrt(sum_k err2_k / sum_k var_k), every joint counting by how
/// much it moves in its own units; the learner passes each channel's share of the motion. A
/// column whose variance is at most 1e-12 max(1, max |reference_k|)^2 (constant) is left out, as
/// is one of weight 0. Allocates; not for a real-time loop. InvalidArgument (message says what)
/// for fewer than 4 bins, a channel index outside the pattern, a weight per column missing,
/// negative or non-finite, or a non-finite reference.
Result cycle_error(const Pattern& pattern, const Eigen::Ref<const Eigen::MatrixXd>& reference,
                   const std::vector<int>& channels, const std::vector<double>& weight, CycleFit* out,
                   std::string* message = nullptr);

/// How the loop of a recording is spliced (splice_loop). The defaults are the values every
/// benchmark was measured with.
struct SpliceOptions {
  /// Loop lengths within this (relative) of n periods are tried ...
  double range = 0.03;
  /// ... each penalised by 1 + (deviation / prior_scale)^2.
  double prior_scale = 0.01;
  /// The seam is judged over this many periods after both ends.
  double seam_periods = 0.25;
  /// A recording in which one period is at least this share loops the most whole periods that
  /// fit (the seam then judged over what is left, down to two grid points); a longer one the
  /// periods that fit with the whole range added.
  double short_share = 0.1;
  /// The loop holds the most whole periods that fit in the recording, or one fewer when its
  /// seam is better by more than (most / fewer) to this power: a period left out of a 3-4 period
  /// recording is a quarter or a third of it (at power 2 the seam chose two of 3.1 periods on a
  /// Kinect take, waveform error 1.10 over the whole recording against 0.44 with three).
  double coverage_power = 4.0;
};

/// A window of a recording replayed as a loop (s from its first sample).
struct LoopWindow {
  bool found = false;  ///< a window of at least two periods was found
  double start = 0.0;
  /// Without a window: the periods that fit (at least one) from the first sample.
  double length = 0.0;
};

/// Splices a recording's loop at a whole number of periods: among windows of about n periods
/// (length within `range` of n T, as an estimate of T is not exact; n the periods that fit, or one
/// fewer) the one whose end continues best into its start, judged in the normalised units of
/// `norm` over seam_periods after both ends (value and slope alike), or over what is left after n
/// periods when a short recording has less (down to two grid points). The recording is read on a
/// grid of min(period / 64, 1 / rate) (rate: its mean sampling rate, Hz); the length is refined
/// below that grid by the vertex of a parabola through the seams of the best length and its
/// neighbours. The learner splices every round's loop with it, the AFS baseline its second stage.
/// Allocates. Not found (start 0, length 0) for a signal validate() refuses, a period or rate that
/// is not finite and > 0, or a normalisation of the wrong size.
LoopWindow splice_loop(const SignalView& signal, const Normalization& norm, double period, double rate,
                       const SpliceOptions& options = {});

}  // namespace pcpg
