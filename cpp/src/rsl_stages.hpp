// Internal to the core: the stages of repeated suggestion learning (pcpg/rsl.hpp), each a
// function with its own inputs and outputs, so that learn_rsl (rsl.cpp) reads as the loop of
// docs/design.md ("Repeated suggestion learning") and every stage is tested on hand-built inputs
// (tests/cpp/test_rsl_stages.cpp).
//
// One round:   schedule_round -> run_round -> read_oscillators -> channel_peaks ->
//              find_fundamental (+ snap_to_loop) -> freeze_pattern -> evaluate_round ->
//              resuggest -> (tempo check, tempo.hpp) -> decide -> splice_loop
//              (pcpg/metrics.hpp)
// At the end:  plan_final_round -> (one more round on the recording's last whole periods) ->
//              keep_final_round, or choose_kept_round when there is no final round.
#pragma once

#include <Eigen/Core>
#include <complex>
#include <memory>
#include <random>
#include <string>
#include <vector>

#include "pcpg/batch.hpp"
#include "pcpg/learner.hpp"
#include "pcpg/metrics.hpp"
#include "pcpg/pattern.hpp"
#include "pcpg/result.hpp"
#include "pcpg/rsl.hpp"

namespace pcpg::rsl {

using Complex = std::complex<double>;

/// A learned component of one channel: one oscillator, or several merged.
struct Peak {
  double w = 0.0;      ///< rad/s
  double A = 0.0;      ///< amplitude (normalised units), >= 0
  double th = 0.0;     ///< phase at the end of the round (rad)
  int harmonic = 0;    ///< multiple of the fundamental, 0 if none
  std::vector<int> oscillators;  ///< the learner's oscillators merged into this peak
};

/// Where an oscillator starts a round.
struct Suggestion {
  double w = 0.0, A = 0.0, th = 0.0;  ///< start frequency, amplitude, phase
  int harmonic = 0;                   ///< of the fundamental it was suggested for; 0 if none
};
using Suggestions = std::vector<std::vector<Suggestion>>;  ///< per channel

// ---- Text --------------------------------------------------------------------------------
std::string fmt(double v, int precision = 4);
/// Periods held, rounded down to two decimals: 1.996 periods must not read as "2".
std::string periods_text(double cycles);
/// "LShoulderRoll, RShoulderRoll": the channels that carry the rhythm, strongest first, at most
/// four named.
std::string carriers(const PeriodEstimate& e, const std::vector<std::string>& names);

// ---- Signal helpers ----------------------------------------------------------------------
/// Sum over j of r_j exp(-i w t_j) on a uniform grid, scaled to an amplitude (2/n).
Complex projection(const Eigen::Ref<const Eigen::VectorXd>& r, double w, double t0, double step);

/// The period to splice the next loop at. The oscillators on a loop of length L can only lock to
/// multiples of 2 pi / L, and the fundamental is snapped to n of them: splicing at the round's own
/// period would let the loop set the period it is spliced at, and a seam that prefers a slightly
/// shorter (or longer) loop ratchets it round after round (0.5 % a round on a two-period loop).
/// The recording's own estimate does not see the loop: when the round's period is within
/// `anchor` of k times the estimate or of the estimate over k (k = 1 .. 4), that is the period;
/// otherwise the round's (the estimate was not the rhythm the rounds found).
double splice_period(double round_period, double estimate_period, double anchor);

// ---- Round 0 -----------------------------------------------------------------------------
struct FirstRound {
  Suggestions suggest;   ///< per channel: harmonics of the estimate (and its half or third)
  double slowest = 0.0;  ///< the slowest suggested fundamental (rad/s)
};
/// Every moving channel starts with oscillators at the harmonics of the estimate up to
/// `ceiling` (at most initial_oscillators), at zero amplitude and phases drawn from `rng`; and at
/// its half or third where the recording repeats better at two or three periods of the estimate
/// (when the tempo drifts the harmonics decorrelate first, and the autocorrelation's first
/// near-highest peak can be a harmonic's period).
FirstRound plan_first_round(const PeriodEstimate& estimate, const std::vector<int>& active, int channels,
                            double duration, double ceiling, const RslOptions& o, std::mt19937& rng);

// ---- Scheduling and running a round ------------------------------------------------------
/// How long a round runs and where it is sampled: a main part, then a tail of `chunks` samples
/// `chunk` apart. The last `short_count` samples (the short tail, a few periods) give each
/// oscillator's local frequency and phase; the pattern is read over the whole tail: from round
/// 1 whole passes of the loop lasting at least min_read_time (at most read_share of the round).
struct RoundSchedule {
  double round_time = 0.0;  ///< main_part + chunks * chunk (whole steps)
  double short_tail = 0.0;
  double main_part = 0.0;
  double chunk = 0.0;
  int chunks = 0;
  int short_count = 0;
};
/// period_guess: the estimate (round 0) or the previous round's period (s).
RoundSchedule schedule_round(int round, double period_guess, double loop_length, const RslOptions& o);

/// The round's eps: first_round_epsilon until the fundamental has settled (`stable`), the
/// gains' after; never more than 2 (RslTuning::max_tracking_ratio w)^2 for a rhythm at w rad/s
/// (the estimate in round 0, the previous round's fundamental after), so that the frequency
/// loop's natural frequency sqrt(eps / 2) stays below that share of the rhythm's.
double round_epsilon(bool stable, double w, const RslOptions& o);

/// The learner's state at the samples of a round's tail.
struct RoundSamples {
  std::vector<double> time;                  ///< learner time of each sample
  std::vector<std::vector<Complex>> phasor;  ///< per oscillator: a_i r_i exp(i th_i) per sample
  std::vector<double> short_mean_w;          ///< per oscillator: state frequency over the short tail
  Eigen::VectorXd mean_offset;               ///< per channel, normalised, over the tail
};
/// Integrates the learner over the loop for the round (one call; the tail sampled by the hook).
Result run_round(Learner& learner, const SignalView& signal, const RoundSchedule& schedule, double loop_start,
                 double loop_length, const RslOptions& o, const ProgressFunction& progress, RoundSamples* samples,
                 History* history, std::string* message);

// ---- Reading the oscillators -------------------------------------------------------------
struct OscillatorReading {
  std::vector<double> loop_speed;   ///< per oscillator: its mean phase speed over the loop (rad/s)
  std::vector<double> local_speed;  ///< ... over the short tail
  std::vector<Complex> mean_phasor; ///< amplitude and phase at the end of the round
  std::vector<std::vector<double>> unwrapped;  ///< unwrapped phase at every sample
};
/// The frequency that matters is the speed of the oscillator's phase, which locks to the signal;
/// the state w_i differs from it by the integrator's error. Each phase is unwrapped against the
/// advance w_i predicts; its slope over the short tail is the local speed. A drifting tempo makes
/// the oscillator follow the local frequency, and the pattern wants the loop's mean: when the
/// tail holds whole passes of the loop, the phase advance over them; else the loop's mean state
/// frequency (from the history) times the ratio of phase speed to state frequency in the short
/// tail.
OscillatorReading read_oscillators(const RoundSamples& samples, const RoundSchedule& schedule, const History& history,
                                   double loop_length, const RslTuning& t);

// ---- Assessing a round -------------------------------------------------------------------
/// Each channel's oscillators as peaks, merged (merge_tolerance) and pruned (prune_amplitude).
std::vector<std::vector<Peak>> channel_peaks(const Learner& learner, const OscillatorReading& reading,
                                             const RslOptions& o);

/// Merges peaks closer than `tolerance` (relative), summing them as phasors, and prunes weak ones.
std::vector<Peak> merge_and_prune(std::vector<Peak> peaks, double tolerance, double prune);

/// The largest frequency in [lo, hi] of which all peaks (energy weighted: amplitude squared
/// times the channel's weight) are integer multiples, refined by least squares; 0 if none. Sets
/// each peak's harmonic (0 for peaks it does not explain).
double find_fundamental(std::vector<std::vector<Peak>>& peaks, const Eigen::VectorXd& weight, double lo, double hi,
                        double ceiling, double tolerance, const RslTuning& t);

/// The factor k >= 1 by which the fundamental `wf` (rad/s) is to be raised: k when the
/// recording's own estimate `w_estimate` is k wf (2 <= k <= t.subharmonic_factors, within
/// t.estimate_multiple, relative) and the demonstration repeats one k-th of a period later about
/// as well as one period later, and at least `min_periodicity` well; else 1. The estimate takes
/// the shortest lag at which the recording repeats nearly as well as at any
/// (PeriodOptions::near_highest); "about as well" here: the periodicity (1 - the mean repeat
/// error over the joints that carry the rhythm, weighted by `weight`) at the shorter lag is within
/// one standard error of the one at the period, taken as (1 - p) / sqrt(n) for the n shorter
/// periods the comparison spans, when the estimate is k wf within `tolerance` (find_fundamental's
/// integer tolerance); further off, at least as high. A signal that truly repeats only at the
/// longer period (a weak fundamental under its second harmonic) repeats measurably worse at the
/// shorter lag, and an exact one (p = 1) allows no difference.
int shorter_period_factor(const SignalView& s, const Normalization& norm, const std::vector<int>& active,
                          const Eigen::VectorXd& weight, double wf, double w_estimate, double tolerance,
                          double min_periodicity, const RslTuning& t);
/// The fundamental `wf` (rad/s), or the recording's own estimate `w_estimate` when that is a few
/// per cent away (more than `tolerance`, at most t.estimate_multiple, relative) and the
/// demonstration repeats better one estimated period later than one period of wf later (and at
/// least `min_periodicity` well). Under heavy noise the oscillators can settle a few per cent off
/// the period the recording repeats at (a 0.646 s wave under 3 cm of noise: 0.613 s, periodicity
/// 0.66 against 0.74 at the estimate's 0.637 s).
double anchor_to_estimate(const SignalView& s, const Normalization& norm, const std::vector<int>& active,
                          const Eigen::VectorXd& weight, double wf, double w_estimate, double tolerance,
                          double min_periodicity, const RslTuning& t);
/// Peaks relabelled for a fundamental k times faster: harmonic h becomes h / k where k divides
/// it, 0 (not a harmonic) otherwise.
void relabel_harmonics(std::vector<std::vector<Peak>>& peaks, int k);

/// The replayed loop is periodic: a fundamental within `snap` periods of fitting it n times is
/// n 2 pi / loop_length (the loop's mean tempo rather than the local one at the end of a round).
double snap_to_loop(double wf, double loop_length, double snap);

// ---- The round's pattern and its error ---------------------------------------------------
struct FrozenPattern {
  std::shared_ptr<const Pattern> pattern;
  double phi_end = 0.0;        ///< phase of the fundamental at the end of the round
  double strongest = -1.0;     ///< amplitude of the strongest k = 1 component (< 0: none)
  int strongest_channel = 0;
};
/// The pattern of the round: each component read against the phase of the fundamental at every
/// sample of the tail, from the oscillator that knows it best (the strongest, weight x A^2), so
/// that relations between components and channels are averaged over the whole tail even where
/// the tempo wanders. At the end of the round the fundamental has the phase of the strongest
/// k = 1 component.
FrozenPattern freeze_pattern(const std::vector<std::vector<Peak>>& peaks, const OscillatorReading& reading,
                             const RoundSamples& samples, const Learner& learner, const Normalization& norm,
                             const std::vector<std::string>& names, const Eigen::VectorXd& weight, int ref_channel,
                             double wf, double ceiling, const RslTuning& t);

/// Waveform error (docs/design.md, "Measuring how well a pattern was learned") of a round: one
/// cycle of the pattern against one period of the demonstration (the mean of its last
/// `max_cycles` periods, at most as many as the loop holds, before the end of the round, at loop
/// time u_end of the loop grid `full`, nf columns over loop_length) on `bins` phases, scored by
/// pcpg::cycle_error (pcpg/metrics.hpp) with the channels weighted by their share of the motion
/// (`weight`); per channel into channel_error (indexed by channel) when given.
double round_waveform_error(const Pattern& pattern, const Normalization& norm, const std::vector<int>& active,
                            const Eigen::VectorXd& weight, const Eigen::MatrixXd& full, double loop_length,
                            double u_end, double period, int max_cycles, int bins, std::vector<double>* channel_error);

struct RoundFit {
  Eigen::MatrixXd residual;  ///< (channels, n): demonstration minus pattern over the error window
  Eigen::VectorXd phase;     ///< phase of the fundamental at each point of the window
  double step = 0.0;         ///< s between points
  double window = 0.0;       ///< s
  double error = 1.0;        ///< against the mean of the last error_cycles periods
  double loop_error = 1.0;   ///< against the mean of every period of the loop
  std::vector<double> channel_error;
};
/// The frozen pattern, anchored at the end of the round, against the last periods the
/// oscillators saw (so that a small frequency error does not masquerade as a waveform error).
RoundFit evaluate_round(const Pattern& pattern, const SignalView& signal, const Normalization& norm,
                        const std::vector<int>& active, const Eigen::VectorXd& weight, double loop_start,
                        double loop_length, double round_time, double wf, double ceiling, double phi_end,
                        const RslTuning& t);

// ---- Re-suggestion -----------------------------------------------------------------------
struct Resuggestion {
  Suggestions next;
  int additions = 0;  ///< oscillators added where the residual holds energy
  int retuned = 0;    ///< survivors restarted at their k w_f (> retune away from it)
  int ref_channel = 0, ref_slot = 0;  ///< the next round's reference
};
/// Survivors (one per harmonic, warm-started; at k w_f once the fundamental is stable), the
/// residual's missing harmonics and its strongest off-harmonic line between `slowest` and the
/// ceiling (when the error is above tolerance), strongest first up to max_oscillators; the
/// strongest k = 1 component becomes the reference, or a new zero-amplitude oscillator at w_f.
/// `slowest` (rad/s) is the slowest fundamental the recording can hold (two periods in it): below
/// it lie only the replayed loop's own lines, and an oscillator started there drifts towards 0 and
/// takes over the channel's mean from the learner's offset, which the pattern then lacks.
Resuggestion resuggest(const std::vector<std::vector<Peak>>& peaks, const RoundFit& fit, const FrozenPattern& frozen,
                       const std::vector<int>& active, int channels, double wf, double ceiling, double slowest,
                       bool stable, int ref_channel, double loop_length, const RslOptions& o);

// ---- The decision ------------------------------------------------------------------------
/// What the decision after a round depends on.
struct RoundFacts {
  int round = 0;
  double error = 1.0;
  double fundamental = 0.0;   ///< rad/s
  bool stable = false;        ///< fundamental within stable_fundamental of the previous round
  bool improving = false;     ///< error below `improvement` times the previous round's
  bool switch_signal = false; ///< the tempo check switches the signal the rounds learn
  bool back_to_original = false;
  double tempo_deviation = 0.0;
  int additions = 0, merged = 0, retuned = 0;
  int raised = 1;             ///< the oscillators' fundamental was raised this many times (shorter_period_factor)
  double anchored_from = 0.0; ///< the oscillators' fundamental replaced by the estimate (anchor_to_estimate), 0: none
  double estimate = 0.0;      ///< the recording's own estimate of the fundamental (rad/s)
};
StopReason decide(const RoundFacts& f, const RslOptions& o);
/// The decision in words (the round log's "decision"), from the reason and the facts.
std::string decision_text(StopReason reason, const RoundFacts& f, const RslOptions& o);

// ---- The kept round ----------------------------------------------------------------------
/// The lowest waveform error among the rounds whose fundamental is confirmed, by the next round
/// (confirm_fundamental) or by the recording's own estimate (`estimate`, rad/s; within
/// estimate_anchor), and the last round with a fundamental; on a tie (kept_round_margin) the
/// later round. `fundamentals`: per round, 0 where it had no pattern. -1 if none had one.
/// On a steady beat (or a copy resampled to one) the error is the one against every period of
/// the loop; a drifting beat smears that mean, and the last periods' error counts.
int choose_kept_round(const std::vector<RslRound>& rounds, const std::vector<double>& fundamentals,
                      double estimate, const RslTuning& t);

// ---- The final round (RslTuning::final_round) ---------------------------------------------
struct FinalLoop {
  bool run = false;    ///< whether a final round is to be learned
  int whole = 0;       ///< whole periods of the recording
  double start = 0.0;  ///< s from the first sample: the last `whole` periods
  double length = 0.0;
};
/// The loop of the final round: the last whole periods of a recording of `duration` s at
/// `period`. Not run (run = false) when fewer than two whole periods fit, after a
/// tempo-corrected copy (`warped`: its time line is not the recording's), or when the loop the
/// rounds learned (loop_start, loop_length) already is that window.
FinalLoop plan_final_round(double duration, double period, double loop_start, double loop_length, bool warped);
/// The final round is kept when its fundamental is within confirm_fundamental of the round's
/// before it (its loop is not the others', so their errors do not compare): returns
/// final_index then, else -1 (and the final round takes no part in choose_kept_round).
int keep_final_round(const std::vector<double>& fundamentals, int final_index, const RslTuning& t);

}  // namespace pcpg::rsl
