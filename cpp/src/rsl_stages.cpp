#include "rsl_stages.hpp"

#include <algorithm>
#include <cmath>
#include <sstream>

#include "pcpg/math.hpp"
#include "tempo.hpp"

namespace pcpg::rsl {

using detail::resample;

namespace {
/// The integer k nearest `ratio` (of a frequency to a fundamental), and whether the ratio lies
/// within find_fundamental's integer tolerance of it: min(max_integer_deviation, tolerance k).
bool near_integer(double ratio, double tolerance, const RslTuning& t, long* k) {
  *k = std::lround(ratio);
  return std::abs(ratio - static_cast<double>(*k)) <=
         std::min(t.max_integer_deviation, tolerance * static_cast<double>(*k));
}
}  // namespace

std::string fmt(double v, int precision) {
  std::ostringstream os;
  os.precision(precision);
  os << v;
  return os.str();
}

std::string periods_text(double cycles) {
  std::ostringstream os;
  os.setf(std::ios::fixed);
  os.precision(2);
  os << std::floor(cycles * 100.0) / 100.0;
  return os.str();
}

std::string carriers(const PeriodEstimate& e, const std::vector<std::string>& names) {
  const std::vector<int>& order = e.carriers;
  std::string out;
  for (size_t i = 0; i < order.size() && i < 4; ++i) {
    if (i > 0) out += ", ";
    out += names[static_cast<size_t>(order[i])];
  }
  if (order.size() > 4) out += " and " + std::to_string(order.size() - 4) + " more";
  return out;
}

Complex projection(const Eigen::Ref<const Eigen::VectorXd>& r, double w, double t0, double step) {
  const Complex rot = std::polar(1.0, -w * step);
  Complex z = std::polar(1.0, -w * t0), sum = 0.0;
  for (Eigen::Index j = 0; j < r.size(); ++j) {
    sum += r[j] * z;
    z *= rot;
    if ((j & 255) == 255) z /= std::abs(z);  // keep the rotating phasor on the unit circle
  }
  return sum * (2.0 / static_cast<double>(r.size()));
}

double find_fundamental(std::vector<std::vector<Peak>>& peaks, const Eigen::VectorXd& weight, double lo, double hi,
                        double ceiling, double tolerance, const RslTuning& t) {
  // Energy of a peak: its amplitude squared times its channel's weight (the channel's share of
  // the motion), so that a joint that barely moves cannot outvote the ones that do.
  std::vector<const Peak*> all;
  std::vector<double> energy;
  double total = 0.0;
  for (size_t c = 0; c < peaks.size(); ++c)
    for (auto& p : peaks[c]) {
      all.push_back(&p);
      energy.push_back(weight[static_cast<Eigen::Index>(c)] * p.A * p.A);
      total += energy.back();
    }
  if (all.empty() || total <= 0.0) return 0.0;
  // A peak is significant next to the largest one, not next to the sum over every channel: with
  // a hundred joints no single peak holds 5 % of the total, and no fundamental would be taken.
  const double largest = *std::max_element(energy.begin(), energy.end());
  std::vector<double> candidates;
  for (const Peak* p : all)
    for (int n = 1; n <= t.fundamental_fractions; ++n) candidates.push_back(p->w / n);
  for (size_t i = 0; i < all.size(); ++i)
    for (size_t j = i + 1; j < all.size(); ++j) {
      const double d = std::abs(all[i]->w - all[j]->w);
      for (int n = 1; n <= t.difference_fractions; ++n) candidates.push_back(d / n);
    }
  std::sort(candidates.begin(), candidates.end(), std::greater<double>());
  // Many channels propose the same frequencies: keep one candidate per 0.1 %, so that the
  // search grows with the number of distinct frequencies, not with the channels squared.
  {
    std::vector<double> distinct;
    for (double f : candidates)
      if (distinct.empty() || f < distinct.back() * (1.0 - t.candidate_resolution)) distinct.push_back(f);
    candidates.swap(distinct);
  }
  auto ratio_ok = [&](double w, double f, int* k_out) {
    long k = 0;
    const bool near = near_integer(w / f, tolerance, t, &k);
    if (k < 1 || k * f > ceiling * (1.0 + tolerance)) return false;
    *k_out = static_cast<int>(k);
    return near;
  };
  // Every kept component should be explained (95 % of the energy); while oscillators are still
  // converging, accept the largest frequency that explains 80 % and leave the rest to the
  // residual of the next round.
  // A missing fundamental is plausible when a low harmonic (2w, or 3w with 4w and 5w) is
  // present; a "fundamental" whose lowest explained harmonic is higher than 4 only fits noise
  // or a drifting frequency, and is not taken.
  for (double share : t.explained_shares)
  for (double f : candidates) {
    if (f < lo * (1.0 - tolerance) || f > hi * (1.0 + tolerance)) continue;
    double explained = 0.0;
    int lowest = 1 << 30;
    for (size_t i = 0; i < all.size(); ++i) {
      int k = 0;
      if (ratio_ok(all[i]->w, f, &k)) {
        explained += energy[i];
        if (energy[i] >= t.significant_energy * largest) lowest = std::min(lowest, k);
      }
    }
    if (explained < share * total || lowest > t.highest_lowest_harmonic) continue;
    // Refine by least squares of w ~ k f, energy weighted.
    double num = 0.0, den = 0.0;
    for (size_t i = 0; i < all.size(); ++i) {
      int k = 0;
      if (ratio_ok(all[i]->w, f, &k)) {
        num += energy[i] * k * all[i]->w;
        den += energy[i] * k * k;
      }
    }
    const double refined = num / den;
    for (auto& ch : peaks)
      for (auto& p : ch) {
        int k = 0;
        p.harmonic = ratio_ok(p.w, refined, &k) ? k : 0;
      }
    return refined;
  }
  for (auto& ch : peaks)
    for (auto& p : ch) p.harmonic = 0;
  return 0.0;
}

int shorter_period_factor(const SignalView& s, const Normalization& norm, const std::vector<int>& active,
                          const Eigen::VectorXd& weight, double wf, double w_estimate, double tolerance,
                          double min_periodicity, const RslTuning& t) {
  if (!(wf > 0.0) || !(w_estimate > 0.0)) return 1;
  const long k = std::lround(w_estimate / wf);
  const double off = std::abs(w_estimate / (static_cast<double>(k) * wf) - 1.0);
  if (k < 2 || k > t.subharmonic_factors || off > t.estimate_multiple) return 1;
  const double D = s.duration();
  const double period = kTwoPi / wf;
  const double at_period = detail::periodicity(s, norm, active, weight, wf);
  const double at_short = detail::periodicity(s, norm, active, weight, k * wf);
  if (at_short < min_periodicity) return 1;
  // Within the integer tolerance the shorter lag may repeat a standard error worse; further off
  // the estimate it must repeat at least as well.
  double spread = 0.0;
  if (off <= tolerance) {
    const double n = std::max(1.0, (D - period) / period) * static_cast<double>(k);  // shorter periods compared
    spread = std::max(0.0, 1.0 - at_period) / std::sqrt(n);
  }
  return at_short >= at_period - spread ? static_cast<int>(k) : 1;
}

double anchor_to_estimate(const SignalView& s, const Normalization& norm, const std::vector<int>& active,
                          const Eigen::VectorXd& weight, double wf, double w_estimate, double tolerance,
                          double min_periodicity, const RslTuning& t) {
  if (!(wf > 0.0) || !(w_estimate > 0.0)) return wf;
  const double off = std::abs(w_estimate / wf - 1.0);
  if (off <= tolerance || off > t.estimate_multiple) return wf;
  const double at_estimate = detail::periodicity(s, norm, active, weight, w_estimate);
  return at_estimate >= min_periodicity && at_estimate > detail::periodicity(s, norm, active, weight, wf) ? w_estimate
                                                                                                           : wf;
}

void relabel_harmonics(std::vector<std::vector<Peak>>& peaks, int k) {
  if (k <= 1) return;
  for (auto& ch : peaks)
    for (auto& p : ch) p.harmonic = p.harmonic % k == 0 ? p.harmonic / k : 0;
}

double round_waveform_error(const Pattern& pattern, const Normalization& norm, const std::vector<int>& active,
                            const Eigen::VectorXd& weight, const Eigen::MatrixXd& full, double loop_length,
                            double u_end, double period, int max_cycles, int bins, std::vector<double>* channel_error) {
  const int nf = static_cast<int>(full.cols());
  const int A = static_cast<int>(active.size());
  const int cycles = std::max(1, std::min(max_cycles, static_cast<int>(std::floor(loop_length / period))));
  // The reference cycle: the last periods of the demonstration averaged, which keeps its
  // shape and averages out sensor noise and cycle-to-cycle jitter; at the phases of
  // pcpg::cycle_error's bins, in the signal's units.
  Eigen::MatrixXd ref = Eigen::MatrixXd::Zero(bins, A);
  for (int m = 0; m < cycles; ++m)
    for (int bin = 0; bin < bins; ++bin) {
      const double back = (m + 1) * period - period * (bin + 0.5) / bins;  // seconds before the end
      const double u = std::fmod(u_end - back + 8.0 * loop_length, loop_length);
      const double pos = u / loop_length * nf;
      const int i0 = static_cast<int>(std::floor(pos)) % nf, i1 = (i0 + 1) % nf;
      for (int a = 0; a < A; ++a) {
        const int c = active[static_cast<size_t>(a)];
        ref(bin, a) += (full(c, i0) + (pos - std::floor(pos)) * (full(c, i1) - full(c, i0))) / cycles;
      }
    }
  std::vector<double> w(static_cast<size_t>(A));
  for (int a = 0; a < A; ++a) {
    const int c = active[static_cast<size_t>(a)];
    ref.col(a) = ref.col(a) * norm.scale[c] + Eigen::VectorXd::Constant(bins, norm.mean[c]);
    w[static_cast<size_t>(a)] = weight[c];
  }
  CycleFit fit;
  if (!ok(cycle_error(pattern, ref, active, w, &fit))) return 1.0;
  if (channel_error)
    for (int a = 0; a < A; ++a)
      (*channel_error)[static_cast<size_t>(active[static_cast<size_t>(a)])] = fit.channel_error[static_cast<size_t>(a)];
  return fit.error;
}

std::vector<Peak> merge_and_prune(std::vector<Peak> peaks, double tolerance, double prune) {
  std::sort(peaks.begin(), peaks.end(), [](const Peak& a, const Peak& b) { return a.w < b.w; });
  std::vector<Peak> out;
  size_t i = 0;
  while (i < peaks.size()) {
    size_t j = i + 1;
    while (j < peaks.size() && peaks[j].w - peaks[j - 1].w <= tolerance * peaks[j - 1].w) ++j;
    Complex z = 0.0;
    double wsum = 0.0, asum = 0.0;
    Peak p;
    for (size_t m = i; m < j; ++m) {
      p.oscillators.insert(p.oscillators.end(), peaks[m].oscillators.begin(), peaks[m].oscillators.end());
      z += std::polar(peaks[m].A, peaks[m].th);
      wsum += peaks[m].A * peaks[m].w;
      asum += peaks[m].A;
    }
    p.w = asum > 0.0 ? wsum / asum : peaks[i].w;
    p.A = std::abs(z);
    p.th = std::arg(z);
    if (p.A >= prune) out.push_back(p);
    i = j;
  }
  return out;
}

double splice_period(double round_period, double estimate_period, double anchor) {
  if (!(estimate_period > 0.0) || !(round_period > 0.0)) return round_period;
  for (int k = 1; k <= 4; ++k)
    for (const double candidate : {k * estimate_period, estimate_period / k})
      if (std::abs(round_period / candidate - 1.0) <= anchor) return candidate;
  return round_period;
}

FirstRound plan_first_round(const PeriodEstimate& estimate, const std::vector<int>& active, int channels,
                            double duration, double ceiling, const RslOptions& o, std::mt19937& rng) {
  std::uniform_real_distribution<double> jitter(-kPi, kPi);
  const double w_estimate = kTwoPi / estimate.period;
  const int harmonics = std::clamp(static_cast<int>(std::floor(ceiling / w_estimate * 1.0001)), 1, o.initial_oscillators);
  FirstRound out;
  out.suggest.resize(static_cast<size_t>(channels));
  out.slowest = w_estimate;
  // The combined autocorrelation at a lag (linear between its points; -2 beyond it).
  const auto comb_at = [&](double period) {
    const double lag = period / estimate.lag_step;
    const int i = static_cast<int>(std::floor(lag));
    if (i + 1 >= static_cast<int>(estimate.acf.size())) return -2.0;
    return estimate.acf[static_cast<size_t>(i)] +
           (lag - i) * (estimate.acf[static_cast<size_t>(i + 1)] - estimate.acf[static_cast<size_t>(i)]);
  };
  const double at_estimate = comb_at(estimate.period);
  const int deepest = o.tuning.first_round_subharmonics;
  for (int d = 2; d <= deepest; ++d)
    if (w_estimate / d >= o.band_low && duration >= 2.0 * d * estimate.period && comb_at(d * estimate.period) > at_estimate)
      out.slowest = w_estimate / d;
  for (int c : active) {
    auto& list = out.suggest[static_cast<size_t>(c)];
    for (int k = 1; k <= harmonics; ++k) list.push_back({k * w_estimate, 0.0, jitter(rng), k});
    for (int d = 2; d <= deepest; ++d)
      if (w_estimate / d >= out.slowest * (1.0 - 1e-9)) list.push_back({w_estimate / d, 0.0, jitter(rng), 0});
  }
  return out;
}

double round_epsilon(bool stable, double w, const RslOptions& o) {
  const double eps = stable ? o.gains.epsilon : o.first_round_epsilon;
  const double bound = o.tuning.max_tracking_ratio * w;
  return std::min(eps, 2.0 * bound * bound);
}

RoundSchedule schedule_round(int round, double period_guess, double loop_length, const RslOptions& o) {
  const RslTuning& t = o.tuning;
  RoundSchedule s;
  double round_time;
  if (round == 0 && o.first_round_time > 0.0)
    round_time = o.first_round_time;
  else
    round_time = std::clamp(o.round_periods * period_guess, o.min_round_time, o.max_round_time);
  s.short_tail = std::min(t.short_tail_share * round_time, std::max(t.short_tail_periods * period_guess, t.short_tail_min));
  // A short loop (a few periods of a 2-5 s recording) is read over as many whole passes as make
  // up min_read_time, at most read_share of the round: the amplitudes wander on the time scale of
  // the learning rate (seconds), and one 2 s pass does not average that out. A loop longer than
  // that is read over read_share of the round. Round 0 knows no period yet and its oscillators
  // may still be moving: a short tail only.
  const double passes = std::min(std::ceil(o.min_read_time / loop_length), std::floor(t.read_share * round_time / loop_length));
  const double read = passes >= 1.0 ? passes * loop_length : t.read_share * round_time;
  const double tail = round == 0 ? s.short_tail : std::max(s.short_tail, read);
  const double spacing = std::min(period_guess / t.samples_per_period, s.short_tail / t.samples_per_short_tail);
  s.chunks = std::clamp(static_cast<int>(std::ceil(tail / spacing)), t.min_samples, t.max_samples);
  // Whole steps only, so that the learner's clock and the replay stay together; rounded up, so
  // that a tail of whole passes is never short of them, by a step or a fraction of one
  // (read_oscillators would then find no whole pass in it and read the frequencies from the
  // state, which lags a wandering tempo: a 45 s take's rounds alternated between 0.500 and
  // 0.505 Hz).
  s.chunk = std::max(1.0, std::ceil(tail / s.chunks / o.dt - 1e-9)) * o.dt;
  s.main_part = std::max(0.0, std::round((round_time - s.chunk * s.chunks) / o.dt)) * o.dt;
  s.round_time = s.main_part + s.chunk * s.chunks;
  s.short_count = std::clamp(static_cast<int>(std::lround(s.short_tail / s.chunk)), 2, s.chunks);
  return s;
}

Result run_round(Learner& learner, const SignalView& signal, const RoundSchedule& schedule, double loop_start,
                 double loop_length, const RslOptions& o, const ProgressFunction& progress, RoundSamples* samples,
                 History* history, std::string* message) {
  const int M = learner.oscillators();
  const int n = schedule.chunks;
  samples->time.clear();
  samples->time.reserve(static_cast<size_t>(n));
  samples->phasor.assign(static_cast<size_t>(M), {});
  for (auto& z : samples->phasor) z.reserve(static_cast<size_t>(n));
  samples->short_mean_w.assign(static_cast<size_t>(M), 0.0);
  samples->mean_offset = Eigen::VectorXd::Zero(learner.channels());
  const int j0 = n - schedule.short_count;  // first sample of the short tail
  BatchOptions bo;
  bo.duration = schedule.round_time;
  bo.dt = o.dt;
  // The assessment needs a history; record at least records_per_round times a round.
  const double least = schedule.round_time / o.tuning.records_per_round;
  bo.record_interval = o.record_interval > 0.0 ? std::min(o.record_interval, least) : least;
  bo.loop_start = loop_start;
  bo.loop_length = loop_length;
  bo.progress_interval = std::max(0.5, schedule.round_time / 50.0);
  bo.sample_start = schedule.main_part;
  bo.sample_interval = schedule.chunk;
  auto sample = [&](long j) {
    if (j >= n) return;
    samples->time.push_back(learner.time());
    samples->mean_offset += learner.offset() / n;
    for (int i = 0; i < M; ++i) {
      const double A = learner.amplitude()[i] * std::hypot(learner.x()[i], learner.y()[i]);
      samples->phasor[static_cast<size_t>(i)].push_back(std::polar(1.0, learner.oscillator_phase(i)) * A);
      if (j >= j0) samples->short_mean_w[static_cast<size_t>(i)] += learner.frequency()[i] / schedule.short_count;
    }
  };
  const Result r = integrate(learner, signal, bo, history, progress, message, sample);
  if (ok(r) && static_cast<int>(samples->time.size()) != n) {
    if (message) *message = "the round sampled " + std::to_string(samples->time.size()) + " of " + std::to_string(n) + " points";
    return Result::InvalidArgument;
  }
  return r;
}

OscillatorReading read_oscillators(const RoundSamples& samples, const RoundSchedule& schedule, const History& history,
                                   double loop_length, const RslTuning& t) {
  const int M = static_cast<int>(samples.phasor.size());
  const int chunks = schedule.chunks;
  const int j0 = chunks - schedule.short_count;
  const double n = static_cast<double>(schedule.short_count);
  const double t_end = samples.time.back();
  // Whole passes of the loop in the tail (which starts a sample spacing before its first sample).
  const double passes = std::floor((t_end - samples.time.front() + schedule.chunk) / loop_length + 1e-6);
  OscillatorReading out;
  out.loop_speed.assign(static_cast<size_t>(M), 0.0);
  out.local_speed = samples.short_mean_w;
  out.mean_phasor.assign(static_cast<size_t>(M), 0.0);
  out.unwrapped.resize(static_cast<size_t>(M));
  for (int i = 0; i < M; ++i) {
    const size_t si = static_cast<size_t>(i);
    const auto& z = samples.phasor[si];
    auto& unwrapped = out.unwrapped[si];
    double& speed_i = out.local_speed[si];
    unwrapped.assign(static_cast<size_t>(chunks), std::arg(z[0]));
    double st = 0.0, sp = 0.0, stt = 0.0, stp = 0.0;
    for (int j = 0; j < chunks; ++j) {
      const size_t sj = static_cast<size_t>(j);
      if (j > 0) {
        const double dt_j = samples.time[sj] - samples.time[sj - 1];
        const double predicted = speed_i * dt_j;
        unwrapped[sj] = unwrapped[sj - 1] + predicted + wrap_pi(std::arg(z[sj]) - std::arg(z[sj - 1]) - predicted);
      }
      if (j < j0) continue;
      const double tj = samples.time[sj] - t_end;
      st += tj; sp += unwrapped[sj]; stt += tj * tj; stp += tj * unwrapped[sj];
    }
    const double den = n * stt - st * st;
    if (den > 0.0 && std::isfinite(den)) {
      const double speed = (n * stp - st * sp) / den;
      if (speed > 0.0 && std::abs(speed / speed_i - 1.0) < t.speed_agreement) {
        if (passes >= 1.0) {
          // The tail holds whole passes of the loop: the phase advance over them is the mean
          // phase speed over the loop itself, whatever the tempo does inside it (the state
          // frequency follows a changing tempo with a lag, and its ratio to the phase speed in
          // the short tail is then no integrator's ratio).
          const double t_from = t_end - passes * loop_length;
          size_t j = 0;
          while (j + 2 < samples.time.size() && samples.time[j + 1] <= t_from) ++j;
          const double slope = (unwrapped[j + 1] - unwrapped[j]) / (samples.time[j + 1] - samples.time[j]);
          const double u_from = unwrapped[j] + slope * (t_from - samples.time[j]);
          out.loop_speed[si] = (unwrapped.back() - u_from) / (passes * loop_length);
        } else {
          // The mean state frequency over the last whole loop (from the history), corrected by
          // the integrator's ratio measured in the short tail.
          double loop_mean = speed_i;
          const Eigen::Index records = history.time.size();
          if (records >= 2) {
            const double record_dt = (history.time[records - 1] - history.time[0]) / (records - 1);
            const Eigen::Index span = std::min<Eigen::Index>(records, static_cast<Eigen::Index>(std::ceil(loop_length / record_dt)));
            if (span * record_dt >= t.loop_coverage * loop_length) loop_mean = history.frequency.col(i).tail(span).mean();
          }
          out.loop_speed[si] = loop_mean * speed / speed_i;
        }
        speed_i = speed;  // for the phase average below (local speed)
      } else {
        out.loop_speed[si] = speed_i;
      }
    }
    for (int j = j0; j < chunks; ++j)
      out.mean_phasor[si] += z[static_cast<size_t>(j)] * std::polar(1.0, speed_i * (t_end - samples.time[static_cast<size_t>(j)])) / n;
  }
  return out;
}

std::vector<std::vector<Peak>> channel_peaks(const Learner& learner, const OscillatorReading& reading,
                                             const RslOptions& o) {
  const int C = learner.channels();
  std::vector<std::vector<Peak>> peaks(static_cast<size_t>(C));
  for (int c = 0; c < C; ++c) {
    std::vector<Peak> raw;
    for (int i = learner.channel_begin(c); i < learner.channel_begin(c) + learner.channel_size(c); ++i) {
      const Complex z = reading.mean_phasor[static_cast<size_t>(i)];
      const double w_i = reading.loop_speed[static_cast<size_t>(i)];
      if (w_i > 0.0) raw.push_back({w_i, std::abs(z), std::arg(z), 0, {i}});
    }
    peaks[static_cast<size_t>(c)] = merge_and_prune(raw, o.merge_tolerance, o.prune_amplitude);
  }
  return peaks;
}

double snap_to_loop(double wf, double loop_length, double snap) {
  if (!(wf > 0.0)) return wf;
  const double in_loop = loop_length * wf / kTwoPi;
  const double whole = std::round(in_loop);
  return whole >= 1.0 && std::abs(in_loop - whole) <= snap ? whole * kTwoPi / loop_length : wf;
}

FrozenPattern freeze_pattern(const std::vector<std::vector<Peak>>& peaks, const OscillatorReading& reading,
                             const RoundSamples& samples, const Learner& learner, const Normalization& norm,
                             const std::vector<std::string>& names, const Eigen::VectorXd& weight, int ref_channel,
                             double wf, double ceiling, const RslTuning& t) {
  const int C = static_cast<int>(peaks.size());
  const int chunks = static_cast<int>(samples.time.size());
  FrozenPattern out;
  out.strongest_channel = ref_channel;
  for (int c = 0; c < C; ++c)
    for (const Peak& pk : peaks[static_cast<size_t>(c)])
      if (pk.harmonic == 1 && pk.A > out.strongest) {
        out.strongest = pk.A;
        out.phi_end = pk.th;
        out.strongest_channel = c;
      }
  if (out.strongest < 0.0) {  // missing fundamental: anchor on the reference oscillator's phase
    const double w_ref = learner.frequency()[learner.reference_index()];
    const long k_ref = std::max(1L, std::lround(w_ref / wf));
    out.phi_end = learner.oscillator_phase(learner.reference_index()) / static_cast<double>(k_ref);
  }
  // The clock: the oscillator that knows the fundamental's phase best (the phase of the k-th
  // harmonic over k wanders as the noise over its amplitude times k). Each component's phase
  // is read against it, as phi_i = k theta - theta_i of the coupled network.
  int clock = -1, clock_k = 1;
  double clock_weight = -1.0;
  for (int c = 0; c < C; ++c)
    for (const Peak& pk : peaks[static_cast<size_t>(c)]) {
      if (pk.harmonic < 1) continue;
      for (int i : pk.oscillators) {
        const double A = std::abs(reading.mean_phasor[static_cast<size_t>(i)]) * pk.harmonic;
        if (weight[c] * A * A > clock_weight) {
          clock_weight = weight[c] * A * A;
          clock = i;
          clock_k = pk.harmonic;
        }
      }
    }
  std::vector<double> fundamental_phase(static_cast<size_t>(chunks), out.phi_end);
  if (clock >= 0) {
    const auto& u = reading.unwrapped[static_cast<size_t>(clock)];
    for (int j = 0; j < chunks; ++j)
      fundamental_phase[static_cast<size_t>(j)] += (u[static_cast<size_t>(j)] - u.back()) / clock_k;
  }
  auto read_component = [&](const Peak& pk) {
    Complex z = 0.0;
    for (int i : pk.oscillators)
      for (int j = 0; j < chunks; ++j)
        z += samples.phasor[static_cast<size_t>(i)][static_cast<size_t>(j)] *
             std::polar(1.0, -pk.harmonic * fundamental_phase[static_cast<size_t>(j)]);
    return z / static_cast<double>(chunks);
  };
  std::vector<Channel> channels(static_cast<size_t>(C));
  for (int c = 0; c < C; ++c) {
    Channel& ch = channels[static_cast<size_t>(c)];
    ch.name = names[static_cast<size_t>(c)];
    ch.offset = norm.mean[c] + norm.scale[c] * samples.mean_offset[c];
    std::vector<std::pair<int, Complex>> sum;
    for (const Peak& pk : peaks[static_cast<size_t>(c)]) {
      if (pk.harmonic < 1 || pk.harmonic * wf > ceiling * t.harmonic_margin) continue;
      auto it = std::find_if(sum.begin(), sum.end(), [&](const auto& e) { return e.first == pk.harmonic; });
      const Complex z = read_component(pk) * norm.scale[c];
      if (it == sum.end()) sum.emplace_back(pk.harmonic, z);
      else it->second += z;
    }
    std::sort(sum.begin(), sum.end(), [](const auto& l, const auto& rr) { return l.first < rr.first; });
    for (const auto& [k, z] : sum)
      if (std::abs(z) > 0.0) ch.components.push_back({k, std::abs(z), wrap_pi(std::arg(z))});
  }
  out.pattern = std::make_shared<const Pattern>(wf, channels, "{}");
  return out;
}

RoundFit evaluate_round(const Pattern& pattern, const SignalView& signal, const Normalization& norm,
                        const std::vector<int>& active, const Eigen::VectorXd& weight, double loop_start,
                        double loop_length, double round_time, double wf, double ceiling, double phi_end,
                        const RslTuning& t) {
  const int C = signal.channels;
  const double period = kTwoPi / wf;
  RoundFit fit;
  const double grid_rate = std::max(t.min_grid_rate, t.grid_points_per_harmonic * ceiling / kTwoPi);
  fit.window = std::min(loop_length, std::max(t.error_window_periods * period, t.error_window_share * loop_length));
  const int n = std::clamp(static_cast<int>(std::ceil(fit.window * grid_rate)), 64, 40000);
  fit.step = fit.window / n;
  const double u_end = std::fmod(round_time, loop_length);  // loop time at the end of the round
  Eigen::MatrixXd demo(C, n);
  fit.residual = Eigen::MatrixXd::Zero(C, n);
  fit.phase.resize(n);
  // The loop window on a uniform grid, shared by the residual and the waveform error. Both read
  // it by linear interpolation, which at grid_points_per_harmonic points per period of the
  // highest harmonic alone would cost several % of that harmonic: the grid is four times finer.
  const Eigen::MatrixXd full = resample(signal, norm, loop_start, loop_length,
                                        std::clamp(static_cast<int>(std::ceil(loop_length * 4.0 * grid_rate)), 64, 400000));
  const int nf = static_cast<int>(full.cols());
  for (int j = 0; j < n; ++j) {  // samples at loop times u_end - window .. u_end (wrapping)
    const double back = fit.window - j * fit.step;  // seconds before the end of the round
    double u = std::fmod(u_end - back + 2.0 * loop_length, loop_length);
    const double pos = u / loop_length * nf;
    const int i0 = static_cast<int>(std::floor(pos)) % nf;
    const int i1 = (i0 + 1) % nf;
    const double frac = pos - std::floor(pos);
    demo.col(j) = full.col(i0) + frac * (full.col(i1) - full.col(i0));
    fit.phase[j] = phi_end - wf * back;
  }
  for (int c : active)
    for (int j = 0; j < n; ++j)
      fit.residual(c, j) = demo(c, j) - (pattern.evaluate(c, fit.phase[j]) - norm.mean[c]) / norm.scale[c];
  fit.channel_error.assign(static_cast<size_t>(C), 0.0);
  fit.error = round_waveform_error(pattern, norm, active, weight, full, loop_length, u_end, period, t.error_cycles,
                                   t.error_bins, &fit.channel_error);
  // The same against the mean of every period of the loop: far less noise in the reference,
  // but a wrong period averages the components it does not fit out of it, so it serves only to
  // choose between rounds that agree on the fundamental (choose_kept_round).
  fit.loop_error = round_waveform_error(pattern, norm, active, weight, full, loop_length, u_end, period, 1 << 20,
                                        t.error_bins, nullptr);
  return fit;
}

Resuggestion resuggest(const std::vector<std::vector<Peak>>& peaks, const RoundFit& fit, const FrozenPattern& frozen,
                       const std::vector<int>& active, int channels, double wf, double ceiling, double slowest,
                       bool stable, int ref_channel, double loop_length, const RslOptions& o) {
  const RslTuning& t = o.tuning;
  Resuggestion out;
  out.next.resize(static_cast<size_t>(channels));
  const int n = static_cast<int>(fit.phase.size());
  for (int c : active) {
    auto& list = out.next[static_cast<size_t>(c)];
    const int kmax = static_cast<int>(ceiling / wf * t.harmonic_margin) + 1;
    std::vector<bool> have(static_cast<size_t>(kmax + 1), false);
    // Survivors: one oscillator per harmonic (components of one harmonic summed as phasors),
    // warm-started at their learned amplitude and phase, and at their learned frequency until
    // the fundamental has settled; after that at k w_f, which pools the estimate of every
    // component: a weak harmonic adapts its frequency slowly, and an oscillator detuned from its
    // component locks to it with a phase lag (detuning over coupling strength).
    for (int k = 1; k <= kmax; ++k) {
      Complex z = 0.0;
      double wsum = 0.0, asum = 0.0;
      for (const Peak& pk : peaks[static_cast<size_t>(c)])
        if (pk.harmonic == k) {
          z += std::polar(pk.A, pk.th);
          wsum += pk.A * pk.w;
          asum += pk.A;
        }
      if (asum <= 0.0 || k * wf > ceiling * t.harmonic_margin) continue;
      have[static_cast<size_t>(k)] = true;
      if (stable && std::abs(wsum / asum / (k * wf) - 1.0) > t.retune) ++out.retuned;
      list.push_back({stable ? k * wf : wsum / asum, std::abs(z), std::arg(z), k});
    }
    // Residual at each missing harmonic, strongest first.
    std::vector<std::pair<double, Suggestion>> candidates;
    const Eigen::VectorXd res = fit.residual.row(c).transpose();
    for (int k = 1; k * wf <= ceiling * 1.0001; ++k) {
      if (static_cast<size_t>(k) < have.size() && have[static_cast<size_t>(k)]) continue;
      Complex acc = 0.0;
      for (int j = 0; j < n; ++j) acc += res[j] * std::polar(1.0, -k * fit.phase[j]);
      acc *= 2.0 / n;
      const double A = std::abs(acc);
      if (A >= o.residual_threshold)
        candidates.push_back({A, {k * wf, A, k * frozen.phi_end + std::arg(acc) + kPi / 2.0, k}});
    }
    // Residual energy away from the harmonics (a wrong fundamental, or a missed component).
    if (fit.error > o.tolerance) {
      const double dw = kTwoPi / (2.0 * loop_length);
      double best_A = 0.0, best_w = 0.0;
      Complex best_z = 0.0;
      for (double f = std::max(o.band_low, slowest); f <= ceiling; f += dw) {
        // Away from the harmonics (within the tolerance of the fundamental test) and from every
        // oscillator of the channel: those are covered above.
        const double kf = f / wf;
        const double kr = std::max(1.0, std::round(kf));
        if (std::abs(kf - kr) <= std::max(o.integer_tolerance * kr, 3.0 * dw / wf)) continue;
        bool near = false;
        for (const Suggestion& g : list) near = near || std::abs(f - g.w) <= std::max(3.0 * dw, 2.0 * o.merge_tolerance * g.w);
        if (near) continue;
        const Complex z = projection(res, f, 0.0, fit.step);
        if (std::abs(z) > best_A) {
          best_A = std::abs(z);
          best_w = f;
          best_z = z;
        }
      }
      if (best_A >= t.off_harmonic_factor * o.residual_threshold) {
        const double th = std::arg(best_z) + kPi / 2.0 + best_w * fit.window;
        candidates.push_back({best_A, {best_w, best_A, th, 0}});
      }
    }
    std::sort(candidates.begin(), candidates.end(), [](const auto& l, const auto& rr) { return l.first > rr.first; });
    for (const auto& cand : candidates) {
      if (static_cast<int>(list.size()) >= o.max_oscillators) break;
      list.push_back(cand.second);
      ++out.additions;
    }
  }
  // Reference: the strongest k = 1 component, or a new zero-amplitude oscillator at w_f.
  out.ref_channel = frozen.strongest > 0.0 ? frozen.strongest_channel : ref_channel;
  out.ref_slot = -1;
  auto& list = out.next[static_cast<size_t>(out.ref_channel)];
  for (size_t i = 0; i < list.size(); ++i)
    if (list[i].harmonic == 1) out.ref_slot = static_cast<int>(i);
  if (out.ref_slot < 0) {
    list.insert(list.begin(), {wf, 0.0, frozen.phi_end, 1});
    out.ref_slot = 0;
  }
  return out;
}

StopReason decide(const RoundFacts& f, const RslOptions& o) {
  if (f.round + 1 >= o.max_rounds) return StopReason::RoundBudget;
  if (f.error <= o.tolerance && f.stable && !f.switch_signal && f.merged == 0) return StopReason::Converged;
  if (f.stable && f.additions == 0 && f.retuned == 0 && !f.improving && !f.switch_signal) return StopReason::NoImprovement;
  return StopReason::Continue;
}

std::string decision_text(StopReason reason, const RoundFacts& f, const RslOptions& o) {
  std::ostringstream why;
  switch (reason) {
    case StopReason::RoundBudget:
      why << "stop: round budget spent (" << o.max_rounds << " rounds)";
      return why.str();
    case StopReason::Converged:
      why << "stop: error " << fmt(f.error, 3) << " <= tolerance with a stable fundamental";
      return why.str();
    case StopReason::NoImprovement: return "stop: no further improvement";
    case StopReason::FundamentalLost: return "stop: the fundamental was lost";
    case StopReason::NoFundamental: return "stop: no periodic component found";
    case StopReason::TooShort: return "stop: recording too short";
    case StopReason::Continue: break;
  }
  why << "next round:";
  if (f.raised > 1) {
    static const char* const part[] = {"", "", "half", "a third of", "a quarter of", "a fifth of", "a sixth of"};
    why << " the oscillators' " << fmt(f.fundamental / f.raised / kTwoPi) << " Hz taken " << f.raised
        << " times faster (the demonstration repeats as well ";
    if (f.raised < 7) why << part[f.raised];
    else why << "1/" << f.raised << " of";
    why << " that period later);";
  }
  if (f.anchored_from > 0.0)
    why << " the oscillators' " << fmt(f.anchored_from / kTwoPi) << " Hz taken at the recording's estimate "
        << fmt(f.estimate / kTwoPi) << " Hz (the demonstration repeats better one estimated period later);";
  if (f.round == 0) why << " first estimate of the fundamental " << fmt(f.fundamental / kTwoPi) << " Hz;";
  else if (!f.stable) why << " fundamental moved to " << fmt(f.fundamental / kTwoPi) << " Hz;";
  if (f.error > o.tolerance) why << " error " << fmt(f.error, 3) << " above tolerance;";
  if (f.additions > 0) why << " " << f.additions << " oscillator(s) suggested where the residual holds energy;";
  if (f.merged > 0) why << " " << f.merged << " oscillator(s) merged into another at the same frequency;";
  if (f.retuned > 0) why << " " << f.retuned << " oscillator(s) restarted at their harmonic of the fundamental;";
  if (f.switch_signal && f.back_to_original)
    why << " the beat is steady (phase within " << fmt(f.tempo_deviation, 2) << " rad of it): back to the demonstration itself;";
  else if (f.switch_signal)
    why << " tempo drifts (phase up to " << fmt(f.tempo_deviation, 2)
        << " rad off a steady beat): demonstration resampled to its mean tempo;";
  why << " loop spliced at a whole number of periods";
  return why.str();
}

FinalLoop plan_final_round(double duration, double period, double loop_start, double loop_length, bool warped) {
  FinalLoop f;
  if (!(period > 0.0) || !(duration > 0.0)) return f;
  f.whole = static_cast<int>(std::floor(duration / period + 1e-9));
  f.start = std::max(0.0, duration - f.whole * period);
  f.length = std::min(duration - f.start, f.whole * period);
  f.run = !warped && f.whole >= 2 &&
          (std::abs(loop_start - f.start) > period / 64.0 || std::abs(loop_length / (f.whole * period) - 1.0) > 1e-3);
  return f;
}

int keep_final_round(const std::vector<double>& fundamentals, int final_index, const RslTuning& t) {
  if (final_index <= 0 || final_index >= static_cast<int>(fundamentals.size())) return -1;
  const double f = fundamentals[static_cast<size_t>(final_index)];
  const double before = fundamentals[static_cast<size_t>(final_index - 1)];
  return f > 0.0 && before > 0.0 && std::abs(f / before - 1.0) < t.confirm_fundamental ? final_index : -1;
}

int choose_kept_round(const std::vector<RslRound>& rounds, const std::vector<double>& fundamentals,
                      double estimate, const RslTuning& t) {
  const int n = static_cast<int>(fundamentals.size());
  int last = -1;
  for (int r = 0; r < n; ++r)
    if (fundamentals[static_cast<size_t>(r)] > 0.0) last = r;
  if (last < 0) return -1;
  int chosen = last;
  auto err = [&](int r) {
    const RslRound& rr = rounds[static_cast<size_t>(r)];
    return rr.tempo_warped || rr.tempo_deviation <= detail::kSteadyBeat ? rr.loop_error : rr.error;
  };
  double best = err(last);
  for (int r = last - 1; r >= 0; --r) {
    const double f = fundamentals[static_cast<size_t>(r)], next_f = fundamentals[static_cast<size_t>(r + 1)];
    if (!(f > 0.0)) continue;
    const bool by_next = next_f > 0.0 && std::abs(f / next_f - 1.0) < t.confirm_fundamental;
    const bool by_estimate = estimate > 0.0 && std::abs(f / estimate - 1.0) <= t.estimate_anchor;
    const double e = err(r);
    if ((by_next || by_estimate) && e < best / t.kept_round_margin) {
      best = e;
      chosen = r;
    }
  }
  return chosen;
}

}  // namespace pcpg::rsl
