// Repeated suggestion learning: the loop of docs/design.md ("Repeated suggestion learning") over
// the stages of rsl_stages.hpp.
#include "pcpg/rsl.hpp"

#include <algorithm>
#include <cmath>
#include <nlohmann/json.hpp>
#include <random>

#include "pcpg/math.hpp"
#include "pcpg/metrics.hpp"
#include "rsl_stages.hpp"
#include "tempo.hpp"

namespace pcpg {

using rsl::carriers;
using rsl::fmt;
using rsl::periods_text;

const char* to_string(StopReason reason) noexcept {
  switch (reason) {
    case StopReason::Continue: return "continue";
    case StopReason::Converged: return "converged";
    case StopReason::NoImprovement: return "no_improvement";
    case StopReason::RoundBudget: return "round_budget";
    case StopReason::FundamentalLost: return "fundamental_lost";
    case StopReason::NoFundamental: return "no_fundamental";
    case StopReason::TooShort: return "too_short";
  }
  return "unknown";
}

namespace {

/// The round log inside the pattern's provenance (schema "rsl-rounds/1"; docs/methods.md): the
/// one record of the rounds, which pcpg.learn's LearnResult.rounds, the command line, the report
/// and the benchmarks all read.
nlohmann::json round_log(const RslResult& result, const std::vector<std::string>& names) {
  nlohmann::json log = nlohmann::json::array();
  for (const RslRound& rr : result.rounds) {
    nlohmann::json e;
    e["round"] = rr.index;
    e["start_time"] = rr.start_time;
    e["simulated_time"] = rr.duration;
    e["loop"] = {rr.loop_start, rr.loop_length};
    e["oscillators"] = nlohmann::json::array();
    for (const auto& f : rr.start_frequencies) e["oscillators"].push_back(f.size());
    e["start_frequencies"] = rr.start_frequencies;
    e["epsilon"] = rr.epsilon;
    e["frequency_held"] = rr.frequency_held;
    e["reference_channel"] = names[static_cast<size_t>(rr.reference_channel)];
    e["frequencies"] = rr.frequencies;
    e["amplitudes"] = rr.amplitudes;
    e["harmonics"] = rr.harmonics;
    e["fundamental"] = rr.fundamental;
    e["error"] = rr.error;
    e["channel_error"] = rr.channel_error;
    e["loop_error"] = rr.loop_error;
    e["integrator"] = rr.integrator == Integrator::RK4 ? "rk4" : "euler";
    e["tempo_deviation"] = rr.tempo_deviation;
    e["tempo_warped"] = rr.tempo_warped;
    e["stop"] = to_string(rr.stop);
    e["decision"] = rr.decision;
    e["best"] = rr.index == result.best_round;
    log.push_back(e);
  }
  return log;
}

/// Ends the round record with a stop reason and its words.
void stop_round(RslRound* rec, StopReason reason, const RslOptions& o) {
  rec->stop = reason;
  rec->decision = rsl::decision_text(reason, rsl::RoundFacts{}, o);
}

}  // namespace

Result learn_rsl(const SignalView& s, const std::vector<std::string>& names, const RslOptions& o, RslResult* result,
                 const RslProgress& progress, std::string* message, const std::string& provenance) {
  auto fail = [&](Result r, const std::string& text) {
    if (message) *message = text;
    return r;
  };
  Result r = validate(s, message);
  if (!ok(r)) return r;
  if (static_cast<int>(names.size()) != s.channels)
    return fail(Result::SizeMismatch, "expected " + std::to_string(s.channels) + " channel names");
  if (!(o.band_low > 0.0) || !(o.band_high > o.band_low) || o.initial_oscillators < 1 ||
      o.max_oscillators < o.initial_oscillators || o.max_rounds < 1 || !(o.dt > 0.0) || !(o.tolerance > 0.0))
    return fail(Result::InvalidArgument,
                "options: need 0 < band_low < band_high, 1 <= initial_oscillators <= max_oscillators, "
                "max_rounds >= 1, dt > 0, tolerance > 0");
  const int C = s.channels;
  const double D = s.duration();
  const double fs = (s.samples - 1) / D;  // mean sampling rate (Hz)
  const double nyquist_quarter = kTwoPi * fs / 4.0;
  if (D < 2.0 * kTwoPi / o.band_high)
    return fail(Result::TooShort, "the recording lasts " + fmt(D) + " s, shorter than two periods of the fastest "
                                  "rhythm in the band (" + fmt(o.band_high / kTwoPi) + " Hz)");
  if (o.band_high * o.dt > Learner::kMaxPhaseStep / 2.0)
    return fail(Result::InvalidArgument, "dt = " + fmt(o.dt) + " s is too large for the band");

  const Normalization norm = compute_normalization(s);
  std::vector<int> active;
  for (int c = 0; c < C; ++c)
    if (!norm.constant[c]) active.push_back(c);
  if (active.empty()) return fail(Result::NoRhythm, "no periodic component found: every channel is constant");
  // The first estimate of the fundamental comes from the recording itself (its autocorrelation,
  // pcpg/metrics.hpp), not from the oscillators on the loop: a short recording replayed as a loop
  // has spectral lines at multiples of 1 / D that round 0 would lock onto. The estimate also
  // decides whether there is a rhythm to learn, and which joints carry it.
  PeriodOptions po;
  po.band_low = o.band_low;
  po.band_high = o.band_high;
  const PeriodEstimate estimate = estimate_period(s, po);
  *result = RslResult{};
  result->estimate = estimate;
  if (!estimate.found) return fail(Result::NoRhythm, "no periodic component found: " + estimate.reason);
  const std::string carried = carriers(estimate, names);
  const std::string rhythm_text = "period " + fmt(estimate.period, 3) + " s (" + fmt(1.0 / estimate.period, 3) +
                                  " Hz), carried by " + carried;
  if (estimate.cycles < 2.0)
    return fail(Result::TooShort, "the recording lasts " + fmt(D, 4) + " s, which holds only " +
                                      periods_text(estimate.cycles) + " periods of its strongest repetition (" +
                                      rhythm_text + "); at least two are needed");
  if (estimate.strength < o.min_strength)
    return fail(Result::NoRhythm, "no periodic component found: the strongest repetition (" + rhythm_text +
                                      ") resembles itself one period later by only " +
                                      fmt(100.0 * std::max(0.0, estimate.strength), 3) + " % (at least " +
                                      fmt(100.0 * o.min_strength, 3) + " % needed)");
  if (estimate.share < o.min_share)
    return fail(Result::NoRhythm, "no periodic component found: the repetition (" + rhythm_text + ") holds only " +
                                      fmt(100.0 * estimate.share, 3) + " % of the motion (at least " +
                                      fmt(100.0 * o.min_share, 3) + " % needed); the rest does not repeat");
  // Learning runs on normalised signals; deciding the fundamental, the periodicity and the
  // overall error of a multi-joint demonstration weighs the joints by how much they carry the
  // rhythm: their share of the motion times their repeat quality squared. A joint that moves
  // without the rhythm is learned (its offset and whatever components it has) but does not vote.
  Eigen::VectorXd weight = Eigen::VectorXd::Zero(C);
  for (int c : active) weight[c] = estimate.channel_weight[static_cast<size_t>(c)];
  const double w_estimate = kTwoPi / estimate.period;

  const RslTuning& tune = o.tuning;
  std::mt19937 rng(o.seed);

  // ---- Round 0: the harmonics of the estimate -------------------------------------------
  const double ceiling0 = o.harmonic_ceiling > 0.0 ? o.harmonic_ceiling : std::min(12.0 * w_estimate, nyquist_quarter);
  rsl::FirstRound first = rsl::plan_first_round(estimate, active, C, D, ceiling0, o, rng);
  rsl::Suggestions suggest = std::move(first.suggest);
  // Reference channel: given, or the channel that carries the rhythm most.
  int ref_channel = o.reference_channel;
  if (ref_channel < 0 || ref_channel >= C || norm.constant[ref_channel]) {
    ref_channel = active.front();
    for (int c : active)
      if (weight[c] > weight[ref_channel]) ref_channel = c;
  }
  int ref_slot = 0;  // index of the reference among the reference channel's suggestions

  // The signal the rounds learn: the demonstration, or its copy at a constant tempo once a
  // round has found its tempo drifting (see "Tempo" below). Both carry their spline slopes,
  // computed once rather than at every integrate() call.
  std::vector<double> slopes(static_cast<size_t>(s.samples) * static_cast<size_t>(C));
  spline_slopes(s, slopes.data());
  SignalView taught = s;
  taught.slopes = slopes.data();
  SignalView warped_view;
  const SignalView* cur = &taught;
  std::vector<double> warp_times, warp_values, warp_slopes;
  bool warped = false;
  // The slowest fundamental the recording can hold: a rhythm must repeat at least twice in it;
  // below that, multiples of the loop's own frequency 1/D (which replaying the recording
  // creates) would pass for a fundamental, and an oscillator started there drifts towards 0.
  const double slowest = std::max(o.band_low, tune.min_periods * kTwoPi / D);
  double fundamental_prev = 0.0, error_prev = 1e300;
  Eigen::VectorXd offset_prev = Eigen::VectorXd::Zero(C);
  bool fundamental_stable = false;
  double simulated = 0.0;
  // Round 0 replays the loop spliced at a whole number of periods of the estimate (the seam chosen
  // by splice_loop).
  double loop_start = 0.0, loop_length = D;
  {
    const LoopWindow loop = splice_loop(taught, norm, estimate.period, fs, tune.splice);
    loop_start = loop.start;
    loop_length = loop.length;
  }
  std::vector<std::shared_ptr<const Pattern>> round_pattern;  // per round; null without a fundamental
  std::vector<double> round_periodicity;
  // The final round (RslTuning::final_round): once the rounds stop, one more learns the
  // recording's last whole periods, the cycle pcpg.metrics.waveform_error folds.
  bool final_round = false;
  int final_index = -1;
  StopReason final_reason = StopReason::Continue;

  for (int round = 0; round < o.max_rounds || final_round; ++round) {
    RslRound rec;
    rec.index = round;
    rec.start_time = simulated;
    rec.loop_start = loop_start;
    rec.loop_length = loop_length;
    rec.reference_channel = ref_channel;
    rec.tempo_warped = warped;

    // ---- Suggest: the learner, started from the suggestions ------------------------------
    auto& ref_list = suggest[static_cast<size_t>(ref_channel)];
    std::swap(ref_list[0], ref_list[static_cast<size_t>(ref_slot)]);  // the reference first
    std::vector<int> counts(static_cast<size_t>(C));
    for (int c = 0; c < C; ++c) counts[static_cast<size_t>(c)] = static_cast<int>(suggest[static_cast<size_t>(c)].size());
    LearnerOptions lo;
    lo.gains = o.gains;
    double fastest = 0.0;
    for (const auto& list : suggest)
      for (const rsl::Suggestion& g : list) fastest = std::max(fastest, g.w);
    lo.integrator = fastest * o.dt > o.rk4_above_phase_step ? Integrator::RK4 : o.integrator;
    rec.integrator = lo.integrator;
    lo.reference_channel = ref_channel;
    // The final round holds the frequencies of a beat that stays near a steady one (RslTuning::
    // final_round_holds_frequency, hold_deviation); a tempo that strays further it follows, as
    // the rounds did.
    const bool steady = !result->rounds.empty() && result->rounds.back().tempo_deviation <= tune.hold_deviation;
    lo.adapt_frequency = !(final_round && steady && tune.final_round_holds_frequency);
    rec.frequency_held = !lo.adapt_frequency;
    // Fast frequency adaptation until the fundamental has settled, the given gains after; for a
    // slow rhythm slower still.
    rec.epsilon = rsl::round_epsilon(fundamental_stable, round == 0 ? w_estimate : fundamental_prev, o);
    lo.gains.epsilon = rec.epsilon;
    lo.gains.tau = o.phase_coupling;
    Learner learner(counts, lo);
    learner.set_normalization(norm.mean, norm.scale);
    const int M = learner.oscillators();
    Eigen::VectorXd x(M), y(M), w(M), a(M), p(M);
    const double sqrt_mu = std::sqrt(o.gains.mu);
    const rsl::Suggestion& ref_s = suggest[static_cast<size_t>(ref_channel)][0];
    rec.start_frequencies.resize(static_cast<size_t>(C));
    rec.history_channel.resize(static_cast<size_t>(M));
    for (int c = 0; c < C; ++c) {
      for (int i = 0; i < counts[static_cast<size_t>(c)]; ++i) {
        const rsl::Suggestion& g = suggest[static_cast<size_t>(c)][static_cast<size_t>(i)];
        const int m = learner.channel_begin(c) + i;
        x[m] = sqrt_mu * std::sin(g.th);
        y[m] = -sqrt_mu * std::cos(g.th);
        w[m] = g.w;
        a[m] = g.A / sqrt_mu;
        p[m] = wrap_pi(g.w / ref_s.w * ref_s.th - g.th);
        rec.start_frequencies[static_cast<size_t>(c)].push_back(g.w);
        rec.history_channel[static_cast<size_t>(m)] = c;
      }
    }
    learner.set_state(x, y, w, a, p, offset_prev);  // offsets warm-started (zero in round 0)

    // ---- Learn: one integration over the loop, its tail sampled ----------------------------
    const double period_guess = round == 0 ? estimate.period : kTwoPi / fundamental_prev;
    const rsl::RoundSchedule schedule = rsl::schedule_round(round, period_guess, loop_length, o);
    const double round_time = schedule.round_time;
    rec.duration = round_time;
    ProgressFunction pf;
    if (progress)
      pf = [&](double done, double) { return progress(round, done, round_time, simulated + done); };
    rsl::RoundSamples samples;
    std::string problem;
    r = rsl::run_round(learner, *cur, schedule, loop_start, loop_length, o, pf, &samples, &rec.history, &problem);
    if (!ok(r)) return fail(r, "round " + std::to_string(round) + ": " + problem);
    if (progress && !progress(round, round_time, round_time, simulated + round_time))
      return fail(Result::Cancelled, "cancelled by the progress callback");
    simulated += round_time;
    offset_prev = samples.mean_offset;
    for (Eigen::Index k = 0; k < rec.history.time.size(); ++k) rec.history.time[k] += rec.start_time;

    // ---- Assess: peaks, the fundamental ------------------------------------------------------
    const rsl::OscillatorReading reading = rsl::read_oscillators(samples, schedule, rec.history, loop_length, tune);
    std::vector<std::vector<rsl::Peak>> peaks = rsl::channel_peaks(learner, reading, o);
    const double ceiling_guess = o.harmonic_ceiling > 0.0 ? o.harmonic_ceiling : nyquist_quarter;
    double lowest = slowest;
    if (round == 0) lowest = std::max(lowest, first.slowest * tune.first_round_floor);
    // The final round learns the cycle of the fundamental the rounds settled on: only that one
    // (within confirm_fundamental) is looked for, and a component the last whole periods hold at
    // another frequency (half of it, on a take whose cycles alternate) stays out of the pattern.
    double highest = o.band_high;
    if (final_round) {
      lowest = std::max(lowest, fundamental_prev * (1.0 - tune.confirm_fundamental));
      highest = fundamental_prev * (1.0 + tune.confirm_fundamental);
    }
    double wf = lowest < highest
                    ? rsl::find_fundamental(peaks, weight, lowest, highest, ceiling_guess, o.integer_tolerance, tune)
                    : 0.0;
    // The period is the shortest one the demonstration repeats at (the final round keeps the
    // settled fundamental).
    int raised = 1;
    double anchored_from = 0.0;
    if (wf > 0.0 && !final_round) {
      raised = rsl::shorter_period_factor(*cur, norm, active, weight, wf, w_estimate, o.integer_tolerance,
                                             o.min_periodicity, tune);
      if (raised > 1) {
        wf *= raised;
        rsl::relabel_harmonics(peaks, raised);
      } else {
        const double anchored = rsl::anchor_to_estimate(*cur, norm, active, weight, wf, w_estimate, o.integer_tolerance,
                                                        o.min_periodicity, tune);
        if (anchored != wf) {
          anchored_from = wf;
          wf = anchored;
        }
      }
    }
    // The oscillators' reading at the end of the round is the local tempo there (a person's
    // tempo drifts within the loop); the loop's mean is the one the pattern wants, and the one
    // the next splice must start from, or each round's loop shortens or lengthens by the drift.
    wf = rsl::snap_to_loop(wf, loop_length, o.loop_snap);
    rec.fundamental = wf;
    rec.frequencies.assign(static_cast<size_t>(C), {});
    rec.amplitudes.assign(static_cast<size_t>(C), {});
    rec.harmonics.assign(static_cast<size_t>(C), {});
    for (int c = 0; c < C; ++c)
      for (const rsl::Peak& pk : peaks[static_cast<size_t>(c)]) {
        rec.frequencies[static_cast<size_t>(c)].push_back(pk.w);
        rec.amplitudes[static_cast<size_t>(c)].push_back(pk.A * norm.scale[c]);
        rec.harmonics[static_cast<size_t>(c)].push_back(pk.harmonic);
      }
    if (!(wf > 0.0)) {
      rec.error = 1.0;
      rec.channel_error.assign(static_cast<size_t>(C), 1.0);
      round_pattern.push_back(nullptr);
      round_periodicity.push_back(0.0);
      const bool none_yet = round == 0 || std::none_of(round_pattern.begin(), round_pattern.end(),
                                                       [](const auto& pp) { return pp != nullptr; });
      stop_round(&rec, none_yet ? StopReason::NoFundamental : StopReason::FundamentalLost, o);
      result->rounds.push_back(std::move(rec));
      if (none_yet)
        return fail(Result::NoRhythm, "no periodic component found: the oscillators found no frequency in the "
                                      "band of which the learned components are multiples");
      break;
    }
    const double period = kTwoPi / wf;
    const double ceiling = o.harmonic_ceiling > 0.0 ? o.harmonic_ceiling : std::min(12.0 * wf, nyquist_quarter);
    if (D < tune.min_periods * period * (1.0 - 1e-9)) {
      stop_round(&rec, StopReason::TooShort, o);
      result->rounds.push_back(std::move(rec));
      return fail(Result::TooShort, "the recording lasts " + fmt(D, 4) + " s, which holds only " +
                                        periods_text(D / period) + " periods of the " + fmt(wf / kTwoPi) +
                                        " Hz rhythm the oscillators found; at least two are needed");
    }

    // Periodicity of the demonstration itself at one period: a ramp or noise is not a rhythm.
    const double rec_periodicity = detail::periodicity(*cur, norm, active, weight, wf);

    // ---- The round's pattern and its error ----------------------------------------------------
    const rsl::FrozenPattern frozen =
        rsl::freeze_pattern(peaks, reading, samples, learner, norm, names, weight, ref_channel, wf, ceiling, tune);
    const rsl::RoundFit fit = rsl::evaluate_round(*frozen.pattern, *cur, norm, active, weight, loop_start, loop_length,
                                                  round_time, wf, ceiling, frozen.phi_end, tune);
    rec.error = fit.error;
    rec.loop_error = fit.loop_error;
    rec.channel_error = fit.channel_error;
    round_pattern.push_back(frozen.pattern);
    round_periodicity.push_back(rec_periodicity);

    // ---- Re-suggest ---------------------------------------------------------------------------
    const bool stable = fundamental_prev > 0.0 && std::abs(wf / fundamental_prev - 1.0) < tune.stable_fundamental;
    rsl::Resuggestion next =
        rsl::resuggest(peaks, fit, frozen, active, C, wf, ceiling, slowest, stable, ref_channel, loop_length, o);

    // ---- Tempo ----------------------------------------------------------------------------------
    // A person's tempo drifts. The oscillators follow the local frequency, the harmonics of a
    // drifting fundamental smear over several oscillators, and the pattern wants the mean tempo
    // and the shape of one cycle. When the tracked phase strays from a straight line and a copy
    // of the demonstration resampled to a constant tempo repeats itself better, the next rounds
    // learn that copy (its period is the mean one). Each round re-tracks the original with its
    // own, better cycle.
    std::vector<double> next_times, next_values;
    double next_phase0 = 0.0, next_slope = 0.0;
    rsl::RoundFacts facts;
    facts.round = round;
    facts.error = rec.error;
    facts.fundamental = wf;
    facts.raised = raised;
    facts.anchored_from = anchored_from;
    facts.estimate = w_estimate;
    facts.stable = stable;
    facts.switch_signal = detail::propose_constant_tempo(taught, norm, active, weight, *frozen.pattern, wf,
                                                         rec_periodicity, warped, &rec.tempo_deviation, &next_times,
                                                         &next_values, &next_phase0, &next_slope,
                                                         &facts.back_to_original);
    facts.tempo_deviation = rec.tempo_deviation;
    facts.improving = rec.error < tune.improvement * error_prev;
    facts.additions = next.additions;
    facts.retuned = next.retuned;
    // Oscillators that converged to one frequency share its component, each with a part that
    // wanders; the merged pool learns it cleanly in one more round before the loop may stop.
    for (const auto& list : peaks)
      for (const rsl::Peak& pk : list)
        if (pk.harmonic >= 1) facts.merged += static_cast<int>(pk.oscillators.size()) - 1;

    // ---- Decide -----------------------------------------------------------------------------
    rec.stop = rsl::decide(facts, o);
    rec.decision = rsl::decision_text(rec.stop, facts, o);
    // The loop the rounds learned is a window of whole periods placed where its seam is best,
    // often not the last periods of the recording (and on a short one fewer than it holds): its
    // cycle is the mean of that window. The final round replays the last whole periods of the
    // recording, frequencies warm-started at the kept fundamental, and its pattern is the mean
    // cycle of all of them. Not after a tempo-corrected copy (its time line is not the
    // recording's) or when the loop already is that window.
    const rsl::FinalLoop last = rsl::plan_final_round(D, period, loop_start, loop_length, warped || facts.switch_signal);
    bool go_final = false;
    if (final_round) {
      rec.stop = final_reason;
      rec.decision = rsl::decision_text(final_reason, facts, o) + "; final round on the recording's last " +
                     std::to_string(last.whole) + " whole periods";
      final_index = round;
    } else if (tune.final_round && rec.stop != StopReason::Continue && last.run) {
      final_reason = rec.stop;
      rec.stop = StopReason::Continue;
      rec.decision = "next round: the final one, on the recording's last " + std::to_string(last.whole) +
                     " whole periods (" + rsl::decision_text(final_reason, facts, o) + ")";
      go_final = true;
    }
    const bool stop = rec.stop != StopReason::Continue;
    result->rounds.push_back(std::move(rec));
    if (stop) break;

    // ---- The next round's signal and loop ----------------------------------------------------
    if (facts.switch_signal && facts.back_to_original) {
      cur = &taught;
      warped = false;
    } else if (facts.switch_signal) {
      warp_times.swap(next_times);
      warp_values.swap(next_values);
      warped_view = SignalView{warp_times.data(), warp_values.data(), static_cast<int>(warp_times.size()), C};
      warp_slopes.resize(warp_values.size());
      spline_slopes(warped_view, warp_slopes.data());
      warped_view.slopes = warp_slopes.data();
      cur = &warped_view;
      warped = true;
    }
    const double ended_at = std::fmod(round_time, loop_length) + loop_start;  // loop time at the end of the round
    if (go_final) {
      loop_start = last.start;
      loop_length = last.length;
      final_round = true;
    } else {
      const LoopWindow loop =
          splice_loop(*cur, norm, rsl::splice_period(period, estimate.period, tune.estimate_anchor), fs, tune.splice);
      loop_start = loop.start;
      loop_length = loop.length;
    }
    // Phases of the suggestions refer to the end of this round; the next round replays the loop
    // from its start, so advance them to the phase the signal has there. On a new signal (a
    // tempo-corrected copy), the cycle's phase at the new loop start is the tracked one (the
    // copy's phase grows at the mean rate from phase0).
    if (facts.switch_signal) {
      const double advance = next_phase0 + next_slope * loop_start - frozen.phi_end;
      for (auto& list : next.next)
        for (rsl::Suggestion& g : list) g.th = wrap_pi(g.th + (g.harmonic > 0 ? g.harmonic : g.w / wf) * advance);
    } else {
      const double shift = loop_start - ended_at;  // seconds from now to the matching point of the signal
      for (auto& list : next.next)
        for (rsl::Suggestion& g : list) g.th = wrap_pi(g.th + g.w * shift);
    }
    suggest = std::move(next.next);
    ref_channel = next.ref_channel;
    ref_slot = next.ref_slot;
    fundamental_stable = stable;
    fundamental_prev = wf;
    error_prev = result->rounds.back().error;
  }

  // ---- The kept round ---------------------------------------------------------------------------
  std::vector<double> fundamentals;
  for (const auto& pp : round_pattern) fundamentals.push_back(pp ? pp->fundamental() : 0.0);
  // The final round is kept when it confirms the fundamental of the round before it (its loop
  // is not the others', so their errors do not compare); else it takes no part in the choice.
  int chosen = rsl::keep_final_round(fundamentals, final_index, tune);
  if (chosen < 0 && final_index >= 0) fundamentals[static_cast<size_t>(final_index)] = 0.0;
  if (chosen < 0) chosen = rsl::choose_kept_round(result->rounds, fundamentals, w_estimate, tune);
  const std::shared_ptr<const Pattern> kept = round_pattern[static_cast<size_t>(chosen)];
  result->best_round = chosen;
  result->periodicity = round_periodicity[static_cast<size_t>(chosen)];
  if (result->periodicity < o.min_periodicity) {
    const double period = kTwoPi / kept->fundamental();
    return fail(Result::NoRhythm, "no periodic component found: over the joints that carry it (" + carried +
                                      "), the recording resembles itself one period (" + fmt(period, 3) +
                                      " s) later by only " + fmt(100.0 * std::clamp(result->periodicity, 0.0, 1.0), 3) +
                                      " %");
  }

  // Provenance: the caller's object plus the estimate and the log of the rounds.
  nlohmann::json prov = nlohmann::json::parse(provenance, nullptr, false);
  if (prov.is_discarded() || !prov.is_object()) prov = nlohmann::json::object();
  prov["method"] = "rsl";
  prov["estimate"] = {{"period", estimate.period},
                      {"strength", estimate.strength},
                      {"share", estimate.share},
                      {"cycles", estimate.cycles},
                      {"channel_periodicity", estimate.channel_periodicity},
                      {"channel_weight", estimate.channel_weight}};
  prov["rounds_schema"] = "rsl-rounds/1";
  prov["rounds"] = round_log(*result, names);
  prov["best_round"] = result->best_round;
  prov["periodicity"] = result->periodicity;
  result->simulated_time = simulated;
  result->pattern = std::make_shared<const Pattern>(kept->fundamental(), kept->all_channels(), prov.dump());
  return Result::Ok;
}

}  // namespace pcpg
