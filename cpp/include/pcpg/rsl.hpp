// Repeated suggestion learning (RSL): rounds of suggest -> learn -> assess -> re-suggest around
// the oscillator pools of pcpg::Learner (docs/design.md, "Repeated suggestion learning").
//
// Before round 0 the recording's own period is estimated from its autocorrelation
// (pcpg/metrics.hpp): it decides whether there is a rhythm to learn (at least two periods, a
// clear repetition, a share of the motion) and which joints carry it, and round 0 starts every
// moving channel at the harmonics of that estimate, replaying a whole number of its periods.
// After each round the learned oscillators are assessed: those that converged to
// one frequency are merged, those with negligible amplitude pruned, and the fundamental w_f is
// identified as the largest frequency in the band of which the kept components are integer
// multiples, judged by their energy (a candidate explaining 95 %, then 80 %, then 50 % of it); its candidates are the kept frequencies, their integer
// fractions and their pairwise differences. The frozen pattern of the round is compared with the
// demonstration over the loop window. The next round keeps the survivors (warm start, snapped to
// k w_f), makes the strongest k = 1 component the reference (or adds a reference at w_f with zero
// amplitude when the fundamental is missing), and adds oscillators at harmonics and at
// non-harmonic frequencies where the residual still holds energy, each started from the
// residual's own amplitude and phase. Once w_f is known the demonstration is replayed over a
// window of a whole number of periods, placed where the seam is smallest. The loop stops when the
// error is under tolerance with a stable fundamental and nothing left to add, or when the round
// or oscillator budget is spent; then a final round replays the recording's last whole periods
// (RslTuning::final_round). The best round's pattern is returned: the final round's when it
// confirms the fundamental.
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

/// The thresholds inside the rounds of repeated suggestion learning, named and documented in one
/// place (docs/methods.md lists them). The defaults are the values every benchmark was measured
/// with; they are not meant to be tuned per recording.
struct RslTuning {
  // ---- Round 0 --------------------------------------------------------------------------
  /// Round 0 may start oscillators at the estimate over 2 .. this (its half, its third) where
  /// the recording repeats better at that multiple of the estimated period.
  int first_round_subharmonics = 3;
  /// Round 0 takes no fundamental slower than this fraction of its slowest suggestion.
  double first_round_floor = 0.75;
  /// Every round's eps is at most 2 (this w)^2 for a rhythm at w rad/s (rsl::round_epsilon).
  /// Linearised and averaged over a cycle, an adapting oscillator's phase error follows its
  /// rhythm's tempo as a loop of natural frequency sqrt(eps / 2) (see
  /// final_round_holds_frequency); this bound keeps that at most half the rhythm's own. With
  /// first_round_epsilon 2 the loop's natural frequency is 1 rad/s, three quarters of a 0.22 Hz
  /// rhythm: ten such cycles in 45 s with a third harmonic and a phase wandering +-0.15 rad threw
  /// round 0's oscillators off to 0.03-0.37 Hz and the take was refused as having no periodic
  /// component. It binds only below 0.32 Hz (0.21 Hz for eps 0.9).
  double max_tracking_ratio = 0.5;
  // ---- Sampling a round -----------------------------------------------------------------
  /// The short tail (each oscillator's local frequency and phase): this many periods, at least
  /// short_tail_min s, at most short_tail_share of the round.
  double short_tail_periods = 3.0;
  double short_tail_min = 1.0;
  double short_tail_share = 0.25;
  /// The read-out covers at most this share of a round.
  double read_share = 0.5;
  /// Samples of the tail: at least this many per period and per short tail ...
  double samples_per_period = 16.0;
  double samples_per_short_tail = 32.0;
  /// ... and between these counts.
  int min_samples = 32;
  int max_samples = 16384;
  /// Each round records its learner state at least this many times (the round log's history).
  double records_per_round = 100.0;
  // ---- Assessing a round ----------------------------------------------------------------
  /// An oscillator's phase speed over the short tail is trusted when within this (relative) of
  /// its state frequency.
  double speed_agreement = 0.2;
  /// A stretch of the history covers the loop when it is at least this share of it.
  double loop_coverage = 0.9;
  /// A fundamental must repeat at least this many times in the recording.
  double min_periods = 2.0;
  /// Components up to harmonic_margin times the harmonic ceiling enter the pattern.
  double harmonic_margin = 1.05;
  // ---- The fundamental (find_fundamental) -------------------------------------------------
  /// Candidates: every kept frequency over 1 .. this ...
  int fundamental_fractions = 16;
  /// ... and every difference of two over 1 .. this.
  int difference_fractions = 4;
  /// Candidates closer than this (relative) are one.
  double candidate_resolution = 1e-3;
  /// A frequency is a multiple k of the fundamental within min(integer_tolerance k, this).
  double max_integer_deviation = 0.25;
  /// Shares of the (weighted) energy the fundamental must explain, tried in turn.
  std::vector<double> explained_shares{0.95, 0.80, 0.50};
  /// A component counts for the lowest explained harmonic from this share of the largest one ...
  double significant_energy = 0.05;
  /// ... and a fundamental whose lowest explained harmonic is above this is not taken.
  int highest_lowest_harmonic = 4;
  /// The period is the shortest the demonstration repeats at: a fundamental of the oscillators
  /// is taken k times faster (k in 2 .. this) when the recording's own estimate is k times it
  /// and the demonstration repeats one k-th of a period later as well as one period later, to
  /// within the spread of that measure (shorter_period_factor). Otherwise slow drift and noise,
  /// which oscillators started at a half or a third of the estimate learn, pass for the lower
  /// harmonics of a subharmonic (a 0.545 s wave under 3 cm of noise was learned as 1.63 s).
  int subharmonic_factors = 6;
  /// ... "k times": within this (relative). Beyond the integer tolerance the shorter lag must
  /// repeat at least as well as the period, not only within the spread. The estimate of a take
  /// of a few periods is good to a few per cent, and the oscillators' subharmonic learned from
  /// its raise and lowering no better (a 0.9 s wave, four periods between a raise and a
  /// lowering: estimate 0.903 s, the oscillators' fundamental 1.743 s, 3.5 % off twice it).
  /// A fundamental this close to the estimate itself, beyond the integer tolerance, is taken at
  /// the estimate when the demonstration repeats better there (anchor_to_estimate).
  double estimate_multiple = 0.06;
  // ---- Error of a round -----------------------------------------------------------------
  /// The error window: at least this many periods, at least error_window_share of the loop.
  double error_window_periods = 3.0;
  double error_window_share = 0.25;
  /// Its grid: points per period of the highest harmonic, and at least this rate (Hz).
  double grid_points_per_harmonic = 4.0;
  double min_grid_rate = 20.0;
  /// The round's error is against the mean of the last this many periods.
  int error_cycles = 5;
  /// Phase bins of one cycle in the waveform error.
  int error_bins = 128;
  // ---- Re-suggestion --------------------------------------------------------------------
  /// The fundamental is stable when within this (relative) of the previous round's ...
  double stable_fundamental = 0.005;
  /// ... and a survivor further than this from its k w_f restarts there.
  double retune = 0.005;
  /// Residual energy away from the harmonics needs this many times residual_threshold.
  double off_harmonic_factor = 2.0;
  // ---- The decision ---------------------------------------------------------------------
  /// A round improves on the previous one when its error is below this fraction of it.
  double improvement = 0.95;
  // ---- The kept round -------------------------------------------------------------------
  /// An earlier round is kept only when the next one confirmed its fundamental within this ...
  double confirm_fundamental = 0.005;
  /// ... and its error is lower by this factor (a tie goes to the later round).
  double kept_round_margin = 1.02;
  // ---- The final round ------------------------------------------------------------------
  /// Once the rounds stop, one more round replays the recording's last whole periods (the
  /// cycle pcpg.metrics.waveform_error folds) rather than the window the seam chose, warm
  /// started from the last round; it is kept when it confirms the fundamental
  /// (confirm_fundamental).
  bool final_round = true;
  /// The final round holds every oscillator's frequency at its harmonic of the settled
  /// fundamental (LearnerOptions::adapt_frequency false); the error still pulls the phases
  /// (eps F in x') and the amplitudes learn as ever. Adapting, an oscillator follows the tempo
  /// like an under-damped phase-locked loop: for a unit-amplitude component its phase error,
  /// linearised and averaged over a cycle, obeys psi'' = -(eps / 2) (psi + psi') + (the tempo's
  /// change), natural frequency sqrt(eps / 2) (0.67 rad/s = 0.11 Hz at eps 0.9), damping ratio
  /// sqrt(eps / 2) / 2 (0.34).
  /// A person's tempo wanders at about that rate, and there the oscillator's phase error is
  /// 1.5 times the wander; an amplitude learned against that phase comes out low by the cosine
  /// of the error (a 45 s, 0.22 Hz lift whose phase wanders +-0.15 rad at 0.1 Hz: every
  /// amplitude 3 % low, waveform error 0.032 against the Fourier fit's 0.007 at the same
  /// period; held, 0.004). Held, the phase follows as a first-order loop, which never
  /// overshoots. The final round learns the mean cycle of periods whose fundamental the rounds
  /// settled, so nothing is lost; it confirms the fundamental by the phase speed it reads.
  bool final_round_holds_frequency = true;
  /// ... when the round before it tracked the beat within this (rad) of a steady one
  /// (RslRound::tempo_deviation). The mean cycle of the last whole periods is smeared by a
  /// wandering phase (harmonic k by about J0(k d)), and a held round learns that mean; further
  /// from a steady beat the final round adapts, as the rounds did. Measured on both sides: the
  /// +-0.4 rad wanders of benchmarks/bench_wander.py (tracked 0.40-0.43 rad) are learned better
  /// held (waveform error 0.059 against 0.205 at 0.22 Hz and 0.03 Hz), a +5 % linear drift over
  /// 30 s (benchmarks/compare.py, tracked 0.73 rad) better adapting (0.073 against 0.150 against
  /// its true cycle; the round before the final one had 0.012, and skipping the final round
  /// beyond this deviation lost more on the shared takes: wave-left-hand_normal_001 0.044 to
  /// 0.150).
  double hold_deviation = 0.5;
  // ---- Splicing the loop ----------------------------------------------------------------
  /// How each round's loop is spliced (pcpg::splice_loop, pcpg/metrics.hpp).
  SpliceOptions splice;
  /// The loop of the next round is spliced at the recording's own period (the estimate, or its
  /// multiple or fraction) when the round's period is within this (relative) of it; see
  /// rsl::splice_period.
  double estimate_anchor = 0.03;
};

/// Why the rounds stopped (RslRound::stop of the last round; Continue on the others).
enum class StopReason {
  Continue,          ///< another round followed
  Converged,         ///< error under tolerance with a stable fundamental, nothing to merge
  NoImprovement,     ///< stable fundamental, nothing to add or retune, error not improving
  RoundBudget,       ///< max_rounds spent
  FundamentalLost,   ///< a later round found no fundamental (the best earlier round is kept)
  NoFundamental,     ///< the first round found no fundamental: no rhythm
  TooShort,          ///< the fundamental found repeats fewer than twice in the recording
};

/// "converged", "no further improvement", ...: the stable key of the round log.
const char* to_string(StopReason reason) noexcept;

struct RslOptions {
  double band_low = 2.0 * 3.14159265358979323846 * 0.15;  ///< lowest fundamental (rad/s)
  double band_high = 2.0 * 3.14159265358979323846 * 5.0;  ///< highest fundamental (rad/s)
  /// Highest harmonic frequency (rad/s); <= 0: min(12 w_f, a quarter of the sampling rate).
  double harmonic_ceiling = 0.0;
  /// Most harmonics of the estimate per channel in round 0; the round may add oscillators at the
  /// estimate's integer fractions (RslTuning::first_round_subharmonics) when the recording repeats
  /// better there, so round 0 can start more than this, and more than max_oscillators.
  int initial_oscillators = 8;
  int max_oscillators = 16;      ///< per channel
  int max_rounds = 6;
  double tolerance = 0.05;       ///< waveform error (RMS / std) under which the loop may stop
  /// Simulated s of round 0; <= 0: like later rounds, round_periods estimated periods within
  /// [min_round_time, max_round_time].
  double first_round_time = 0.0;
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
  /// ... and hold at least this share of the motion, or there is no rhythm to learn. The
  /// motion is every joint's variance, so a raise, a lowering or an ill-conditioned ElbowYaw's
  /// jumps count in it: the trustworthy shared takes hold 11-98 %, but cut to 60 % of a
  /// depth-camera take or under 3 cm of noise 3.6-4.8 %, while no shared take without a rhythm
  /// is refused by this rule (each is too short or too weak first); motion without rhythm
  /// (a raise with noise, a tremor under a raise) holds under 0.01 %.
  double min_share = 0.02;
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
  RslTuning tuning{};                ///< the thresholds inside the rounds
};

/// What one round did.
struct RslRound {
  int index = 0;
  double start_time = 0.0;   ///< simulated s before the round
  double duration = 0.0;     ///< simulated s of the round
  double loop_start = 0.0, loop_length = 0.0;  ///< replayed window (s from the first sample)
  double epsilon = 0.0;
  bool frequency_held = false;  ///< the frequencies were held (RslTuning::final_round_holds_frequency)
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
  StopReason stop = StopReason::Continue;  ///< why the loop stopped after this round, if it did
  std::string decision;      ///< in words: why another round followed, or why the loop stopped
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
