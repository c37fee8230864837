// Internal to the core: the demonstration on a uniform grid, its periodicity, and the tempo check
// of repeated suggestion learning (tracking a drifting beat and resampling to the mean tempo).
#pragma once

#include <Eigen/Core>
#include <vector>

#include "pcpg/batch.hpp"
#include "pcpg/pattern.hpp"

namespace pcpg::detail {

/// A beat whose tracked phase stays within this of a straight line (rad) is steady.
constexpr double kSteadyBeat = 0.25;

/// The (normalised) demonstration interpolated on a uniform grid of n points over
/// [begin, begin + length) (seconds from the first sample): (channels, n).
Eigen::MatrixXd resample(const SignalView& s, const Normalization& norm, double begin, double length, int n);

/// How much the demonstration resembles itself one period (2 pi / w) later: 1 - E|x(t + T) -
/// x(t)|^2 / (2 var x), channels weighted by `weight`; about 0 for noise. A slow drift of the
/// posture lowers it only by its own size: a ramp, whose differences one period apart are small,
/// is refused before learning by the period estimate (pcpg/metrics.hpp), whose autocorrelation
/// has no prominent peak for it.
double periodicity(const SignalView& s, const Normalization& norm, const std::vector<int>& active,
                   const Eigen::VectorXd& weight, double w);

/// The tempo check of a round. Slides one cycle of `pattern` (fundamental wf) along the
/// demonstration half a period at a time and finds, window by window, the phase at which it
/// fits best (one phase for all channels, each weighted by its share of the motion). A steady
/// tempo gives a straight line. When the tracked phase strays from it by more than 0.25 rad,
/// resamples the demonstration to its mean tempo (tracking it again twice with the copy's own
/// mean cycle, which mends a poor round cycle); true when that copy repeats itself clearly
/// (periodicity >= 0.5) and better than the signal the round learned (up by 0.05, or by 0.02
/// over an earlier copy: `warped`). Fills the copy (times, and values as samples x channels in raw units), its
/// phase at the first sample (the copy's phase at t is phase0 + slope t) and its frequency
/// (the mean one); deviation: the largest phase off the steady beat (rad), set in any case.
/// A cycle that does not fit makes the tracked phase jump from window to window: no copy unless
/// the deviation is also more than three times the RMS second difference of the tracked phase. When the rounds learn a copy (`warped`) and the
/// original turns out steady after all, returns true with `original` set (phase0 and slope
/// then describe the original's steady beat).
bool propose_constant_tempo(const SignalView& s, const Normalization& norm, const std::vector<int>& active,
                            const Eigen::VectorXd& weight, const Pattern& pattern, double wf,
                            double current_periodicity, bool warped, double* deviation, std::vector<double>* times,
                            std::vector<double>* values, double* phase0, double* slope, bool* original);

}  // namespace pcpg::detail
