#include "pcpg/rsl.hpp"

#include <algorithm>
#include <cmath>
#include <complex>
#include <nlohmann/json.hpp>
#include <random>
#include <sstream>

#include "pcpg/math.hpp"
#include "pcpg/metrics.hpp"
#include "golden.hpp"
#include "tempo.hpp"

namespace pcpg {
namespace {

using detail::golden_section_min;
using detail::kSteadyBeat;
using detail::periodicity;
using detail::propose_constant_tempo;
using detail::resample;
using Complex = std::complex<double>;

struct Peak {
  double w = 0.0;      // rad/s
  double A = 0.0;      // amplitude (normalised units), >= 0
  double th = 0.0;     // phase at the end of the round (rad)
  int harmonic = 0;    // multiple of the fundamental, 0 if none
  std::vector<int> oscillators;  // the learner's oscillators merged into this peak
};

struct Suggestion {
  double w = 0.0, A = 0.0, th = 0.0;  // start frequency, amplitude, phase
  int harmonic = 0;                   // of the fundamental it was suggested for; 0 if none
};

std::string fmt(double v, int precision = 4) {
  std::ostringstream os;
  os.precision(precision);
  os << v;
  return os.str();
}

/// Sum over j of r_j exp(-i w t_j) on a uniform grid, scaled to an amplitude (2/n).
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

/// The largest frequency in [lo, hi] of which all peaks (energy weighted, 95 %) are integer
/// multiples; 0 if none. Sets each peak's harmonic (0 for peaks it does not explain).
double find_fundamental(std::vector<std::vector<Peak>>& peaks, const Eigen::VectorXd& weight, double lo, double hi,
                        double ceiling, double tolerance) {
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
    for (int n = 1; n <= 16; ++n) candidates.push_back(p->w / n);
  for (size_t i = 0; i < all.size(); ++i)
    for (size_t j = i + 1; j < all.size(); ++j) {
      const double d = std::abs(all[i]->w - all[j]->w);
      for (int n = 1; n <= 4; ++n) candidates.push_back(d / n);
    }
  std::sort(candidates.begin(), candidates.end(), std::greater<double>());
  // Many channels propose the same frequencies: keep one candidate per 0.1 %, so that the
  // search grows with the number of distinct frequencies, not with the channels squared.
  {
    std::vector<double> distinct;
    for (double f : candidates)
      if (distinct.empty() || f < distinct.back() * (1.0 - 1e-3)) distinct.push_back(f);
    candidates.swap(distinct);
  }
  auto ratio_ok = [&](double w, double f, int* k_out) {
    const double ratio = w / f;
    const long k = std::lround(ratio);
    if (k < 1 || k * f > ceiling * (1.0 + tolerance)) return false;
    const double allowed = std::min(0.25, tolerance * static_cast<double>(k));
    *k_out = static_cast<int>(k);
    return std::abs(ratio - static_cast<double>(k)) <= allowed;
  };
  // Every kept component should be explained (95 % of the energy); while oscillators are still
  // converging, accept the largest frequency that explains 80 % and leave the rest to the
  // residual of the next round.
  // A missing fundamental is plausible when a low harmonic (2w, or 3w with 4w and 5w) is
  // present; a "fundamental" whose lowest explained harmonic is higher than 4 only fits noise
  // or a drifting frequency, and is not taken.
  for (double share : {0.95, 0.80, 0.50})
  for (double f : candidates) {
    if (f < lo * (1.0 - tolerance) || f > hi * (1.0 + tolerance)) continue;
    double explained = 0.0;
    int lowest = 1 << 30;
    for (size_t i = 0; i < all.size(); ++i) {
      int k = 0;
      if (ratio_ok(all[i]->w, f, &k)) {
        explained += energy[i];
        if (energy[i] >= 0.05 * largest) lowest = std::min(lowest, k);
      }
    }
    if (explained < share * total || lowest > 4) continue;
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

/// Waveform error (DESIGN.md) of a round: one cycle of the pattern against one period of the
/// demonstration (the mean of its last `max_cycles` periods, at most as many as the loop holds,
/// before the end of the round, at loop time u_end of the loop grid `full`, nf columns over
/// loop_length) on the same phase grid, best circular shift (one shift for all channels, so
/// their relative phases count), RMS over the standard deviation, channels weighted by their
/// share of the motion; per channel into channel_error when given. A frequency error or a
/// drifting tempo does not enter it; the fundamental is judged separately.
double round_waveform_error(const Pattern& pattern, const Normalization& norm, const std::vector<int>& active,
                            const Eigen::VectorXd& weight, const Eigen::MatrixXd& full, double loop_length,
                            double u_end, double period, int max_cycles, std::vector<double>* channel_error) {
  const int nf = static_cast<int>(full.cols());
  const int bins = 128;
  const int A = static_cast<int>(active.size());
  const int cycles = std::max(1, std::min(max_cycles, static_cast<int>(std::floor(loop_length / period))));
  Eigen::MatrixXd cycle(A, bins), ref(A, bins);
  for (int a = 0; a < A; ++a)
    for (int bin = 0; bin < bins; ++bin)
      cycle(a, bin) = (pattern.evaluate(active[static_cast<size_t>(a)], kTwoPi * bin / bins) -
                       norm.mean[active[static_cast<size_t>(a)]]) / norm.scale[active[static_cast<size_t>(a)]];
  // The reference cycle: the last periods of the demonstration averaged, which keeps its
  // shape and averages out sensor noise and cycle-to-cycle jitter.
  ref.setZero();
  for (int m = 0; m < cycles; ++m)
    for (int bin = 0; bin < bins; ++bin) {
      const double back = (m + 1) * period - period * bin / bins;  // seconds before the end
      const double u = std::fmod(u_end - back + 8.0 * loop_length, loop_length);
      const double pos = u / loop_length * nf;
      const int i0 = static_cast<int>(std::floor(pos)) % nf, i1 = (i0 + 1) % nf;
      for (int a = 0; a < A; ++a) {
        const int c = active[static_cast<size_t>(a)];
        ref(a, bin) += (full(c, i0) + (pos - std::floor(pos)) * (full(c, i1) - full(c, i0))) / cycles;
      }
    }
  Eigen::VectorXd var(A);
  for (int a = 0; a < A; ++a) var[a] = std::max(1e-12, (ref.row(a).array() - ref.row(a).mean()).square().mean());
  // The best shift on the bin grid first, then refined between the neighbouring bins: a
  // shift quantised to 1/128 period alone costs up to 1.2 % per harmonic order (k pi / 128).
  double best = 1e300;
  int best_shift = 0;
  Eigen::VectorXd e_sum = Eigen::VectorXd::Zero(A), err2(A);
  for (int shift = 0; shift < bins; ++shift) {
    err2.setZero();
    for (int bin = 0; bin < bins; ++bin)
      for (int a = 0; a < A; ++a) {
        const double d = cycle(a, (bin + shift) % bins) - ref(a, bin);
        err2[a] += d * d;
      }
    double total = 0.0;
    for (int a = 0; a < A; ++a) total += weight[active[static_cast<size_t>(a)]] * err2[a] / var[a];
    if (total < best) {
      best = total;
      best_shift = shift;
      e_sum = (err2.array() / bins / var.array()).sqrt();
    }
  }
  // Golden-section search over the shift (radians of the fundamental's phase).
  auto shifted = [&](double shift, Eigen::VectorXd* e) {
    e->setZero();
    for (int a = 0; a < A; ++a) {
      const int c = active[static_cast<size_t>(a)];
      for (int bin = 0; bin < bins; ++bin) {
        const double d = (pattern.evaluate(c, kTwoPi * bin / bins + shift) - norm.mean[c]) / norm.scale[c] - ref(a, bin);
        (*e)[a] += d * d;
      }
    }
    double total = 0.0;
    for (int a = 0; a < A; ++a) total += weight[active[static_cast<size_t>(a)]] * (*e)[a] / var[a];
    return total;
  };
  {
    const double shift = golden_section_min([&](double sh) { return shifted(sh, &err2); },
                                            kTwoPi * (best_shift - 1) / bins, kTwoPi * (best_shift + 1) / bins, 1e-9);
    const double total = shifted(shift, &err2);
    if (total < best) e_sum = (err2.array() / bins / var.array()).sqrt();
  }
  double sq = 0.0, weights = 0.0;
  for (int a = 0; a < A; ++a) {
    const int c = active[static_cast<size_t>(a)];
    const double e = e_sum[a];
    if (channel_error) (*channel_error)[static_cast<size_t>(c)] = e;
    sq += weight[c] * e * e;
    weights += weight[c];
  }
  return std::sqrt(sq / weights);
}

/// Splices the loop at a whole number of periods: among windows of about n periods (length
/// within 3 % of n T, as the estimate of T is not exact) the one whose end continues best into
/// its start, judged over a quarter period after both (value and slope alike), or over what is
/// left after n periods when a short recording has less (down to two grid points: a recording of
/// 3.2 periods then loops three of them instead of two). fs: sampling rate (Hz). Sets
/// loop_start and loop_length (s from the first sample).
void splice_loop(const SignalView& s, const Normalization& norm, double period, double fs, double* loop_start,
                 double* loop_length) {
  const double grid_dt = std::min(period / 64.0, 1.0 / fs);
  const double Dc = s.duration();
  const int ng = static_cast<int>(std::ceil(Dc / grid_dt)) + 1;
  const Eigen::MatrixXd g = resample(s, norm, 0.0, Dc, ng);
  const double h = Dc / ng;
  const int periods = static_cast<int>(std::floor(Dc / (period * 1.03)));
  const int quarter = std::max(2, static_cast<int>(std::lround(0.25 * period / h)));
  int span = quarter;  // grid points the seam is judged over, for the window count at hand
  auto seam_of = [&](int si, int li) {
    double seam = 0.0;
    for (int q = 0; q < span; ++q) seam += (g.col(si + q) - g.col(si + li + q)).squaredNorm();
    return seam / span;
  };
  double best = 1e300;
  int best_si = -1, best_li = 0, best_span = quarter;
  *loop_start = 0.0;
  *loop_length = std::max(1, periods) * period;
  for (int n_p = std::max(2, periods); n_p >= std::max(2, periods - 1); --n_p) {
    span = std::clamp(ng - 1 - static_cast<int>(std::lround(n_p * period / h)), 2, quarter);
    // Prefer longer windows: they hold more of the demonstration (a loop of two of a
    // recording's three periods leaves a third of it unlearned).
    const double longer = static_cast<double>(periods) / n_p;
    for (int li = static_cast<int>(std::floor(n_p * period * 0.97 / h)); li <= static_cast<int>(std::ceil(n_p * period * 1.03 / h)); ++li) {
      // The seam decides the length only where it clearly prefers one: on a noisy recording
      // every length has about the same seam, and the window's edge, 3 % off, would win by
      // chance and set the period the oscillators learn (the loop's, not the signal's). A
      // length 1 % off n T costs twice its seam; on a clean signal the true length's seam is
      // near zero and wins regardless.
      const double off = (li * h / (n_p * period) - 1.0) / 0.01;
      const double prior = 1.0 + off * off;
      for (int si = 0; si + li + span < ng; si += std::max(1, span / 4)) {
        const double seam = seam_of(si, li) * longer * longer * prior;
        if (seam < best) {
          best = seam;
          best_si = si;
          best_li = li;
          best_span = span;
        }
      }
    }
  }
  if (best_si >= 0) {
    // The grid quantises the length to h (up to 1/64 period): a loop that long is off by a
    // fraction of a period at every pass, and the oscillators lock to the loop instead of the
    // signal (a frequency bias of that fraction over the number of periods). The seam is
    // quadratic in the length near its minimum: take the vertex of the parabola through the
    // best length and its two neighbours.
    double offset = 0.0;
    span = best_span;
    if (best_li > 1 && best_si + best_li + 1 + span < ng) {
      const double sm = seam_of(best_si, best_li - 1), s0 = seam_of(best_si, best_li),
                   sp = seam_of(best_si, best_li + 1);
      const double curvature = sm - 2.0 * s0 + sp;
      if (curvature > 0.0) offset = std::clamp(0.5 * (sm - sp) / curvature, -0.5, 0.5);
    }
    *loop_start = best_si * h;
    *loop_length = (best_li + offset) * h;
  }
}

/// Merges peaks closer than `tolerance` (relative), summing them as phasors, and prunes weak ones.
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

/// Periods held, rounded down to two decimals: 1.996 periods must not read as "2".
std::string periods_text(double cycles) {
  std::ostringstream os;
  os.setf(std::ios::fixed);
  os.precision(2);
  os << std::floor(cycles * 100.0) / 100.0;
  return os.str();
}

/// "LShoulderRoll, RShoulderRoll": the channels that carry the rhythm, strongest first, at most
/// four named.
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

  std::mt19937 rng(o.seed);
  std::uniform_real_distribution<double> jitter(-kPi, kPi);

  // Round-0 suggestions: every moving channel starts with oscillators at the harmonics of the
  // estimate, up to the harmonic ceiling, at zero amplitude and phases drawn from the seed; the
  // frequencies adapt from there (fast, first_round_epsilon), and the assessment of round 0 finds
  // the fundamental they agree on.
  std::vector<std::vector<Suggestion>> suggest(static_cast<size_t>(C));
  const double ceiling0 = o.harmonic_ceiling > 0.0 ? o.harmonic_ceiling : std::min(12.0 * w_estimate, nyquist_quarter);
  const int harmonics0 = std::clamp(static_cast<int>(std::floor(ceiling0 / w_estimate * 1.0001)), 1, o.initial_oscillators);
  // Below the estimate, its half or third where the recording repeats better at twice or three
  // times the estimated period: when the tempo drifts, the harmonics decorrelate first, and the
  // autocorrelation's first near-highest peak can be a harmonic's period. An oscillator there lets
  // round 0 find the true fundamental. Round 0 takes no fundamental slower than that.
  double slowest0 = w_estimate;
  {
    const auto comb_at = [&](double period) {
      const double lag = period / estimate.lag_step;
      const int i = static_cast<int>(std::floor(lag));
      if (i + 1 >= static_cast<int>(estimate.acf.size())) return -2.0;
      return estimate.acf[static_cast<size_t>(i)] +
             (lag - i) * (estimate.acf[static_cast<size_t>(i + 1)] - estimate.acf[static_cast<size_t>(i)]);
    };
    const double at_estimate = comb_at(estimate.period);
    for (int d = 2; d <= 3; ++d)
      if (w_estimate / d >= o.band_low && D >= 2.0 * d * estimate.period && comb_at(d * estimate.period) > at_estimate)
        slowest0 = w_estimate / d;
  }
  for (int c : active) {
    auto& list = suggest[static_cast<size_t>(c)];
    for (int k = 1; k <= harmonics0; ++k) list.push_back({k * w_estimate, 0.0, jitter(rng), k});
    for (int d = 2; d <= 3; ++d)
      if (w_estimate / d >= slowest0 * (1.0 - 1e-9)) list.push_back({w_estimate / d, 0.0, jitter(rng), 0});
  }
  // Reference channel: given, or the channel that carries the rhythm most.
  int ref_channel = o.reference_channel;
  if (ref_channel < 0 || ref_channel >= C || norm.constant[ref_channel]) {
    ref_channel = active.front();
    for (int c : active)
      if (weight[c] > weight[ref_channel]) ref_channel = c;
  }
  int ref_slot = 0;  // index of the reference among the reference channel's suggestions

  double loop_start = 0.0, loop_length = D;
  // The signal the rounds learn: the demonstration, or its copy at a constant tempo once a
  // round has found its tempo drifting (see "Tempo" below).
  // Both carry their spline slopes, computed once rather than at every integrate() call.
  std::vector<double> slopes(static_cast<size_t>(s.samples) * static_cast<size_t>(C));
  spline_slopes(s, slopes.data());
  SignalView taught = s;
  taught.slopes = slopes.data();
  SignalView warped_view;
  const SignalView* cur = &taught;
  std::vector<double> warp_times, warp_values, warp_slopes;
  bool warped = false;
  double fundamental_prev = 0.0, error_prev = 1e300;
  Eigen::VectorXd offset_prev = Eigen::VectorXd::Zero(C);
  bool fundamental_stable = false;
  double simulated = 0.0;
  // Round 0 already replays a whole number of periods of the estimate: no seam.
  splice_loop(taught, norm, estimate.period, fs, &loop_start, &loop_length);
  std::shared_ptr<const Pattern> best_pattern;
  std::vector<std::shared_ptr<const Pattern>> round_pattern;  // per round; null without a fundamental
  std::vector<double> round_periodicity;
  std::string decision;

  for (int round = 0; round < o.max_rounds; ++round) {
    RslRound rec;
    rec.index = round;
    rec.start_time = simulated;
    rec.loop_start = loop_start;
    rec.loop_length = loop_length;
    rec.reference_channel = ref_channel;
    rec.tempo_warped = warped;

    // Put the reference first in its channel.
    auto& ref_list = suggest[static_cast<size_t>(ref_channel)];
    std::swap(ref_list[0], ref_list[static_cast<size_t>(ref_slot)]);

    std::vector<int> counts(static_cast<size_t>(C));
    for (int c = 0; c < C; ++c) counts[static_cast<size_t>(c)] = static_cast<int>(suggest[static_cast<size_t>(c)].size());
    LearnerOptions lo;
    lo.gains = o.gains;
    double fastest = 0.0;
    for (const auto& list : suggest)
      for (const Suggestion& g : list) fastest = std::max(fastest, g.w);
    lo.integrator = fastest * o.dt > o.rk4_above_phase_step ? Integrator::RK4 : o.integrator;
    rec.integrator = lo.integrator;
    lo.reference_channel = ref_channel;
    // Fast frequency adaptation until the fundamental has settled, the given gains after.
    rec.epsilon = fundamental_stable ? o.gains.epsilon : o.first_round_epsilon;
    lo.gains.epsilon = rec.epsilon;
    lo.gains.tau = o.phase_coupling;
    Learner learner(counts, lo);
    learner.set_normalization(norm.mean, norm.scale);
    const int M = learner.oscillators();
    Eigen::VectorXd x(M), y(M), w(M), a(M), p(M), c0 = Eigen::VectorXd::Zero(C);
    const double sqrt_mu = std::sqrt(o.gains.mu);
    const Suggestion& ref_s = suggest[static_cast<size_t>(ref_channel)][0];
    const double ref_th = ref_s.th;
    rec.start_frequencies.resize(static_cast<size_t>(C));
    rec.history_channel.resize(static_cast<size_t>(M));
    for (int c = 0; c < C; ++c) {
      for (int i = 0; i < counts[static_cast<size_t>(c)]; ++i) {
        const Suggestion& g = suggest[static_cast<size_t>(c)][static_cast<size_t>(i)];
        const int m = learner.channel_begin(c) + i;
        x[m] = sqrt_mu * std::sin(g.th);
        y[m] = -sqrt_mu * std::cos(g.th);
        w[m] = g.w;
        a[m] = g.A / sqrt_mu;
        const double k = g.w / ref_s.w;
        p[m] = wrap_pi(k * ref_th - g.th);
        rec.start_frequencies[static_cast<size_t>(c)].push_back(g.w);
        rec.history_channel[static_cast<size_t>(m)] = c;
      }
    }
    c0 = offset_prev;  // warm start of the offsets (zero in round 0)
    learner.set_state(x, y, w, a, p, c0);

    double round_time;
    if (round == 0 && o.first_round_time > 0.0) {
      round_time = o.first_round_time;
    } else {
      const double w_round = round == 0 ? w_estimate : fundamental_prev;
      round_time = std::clamp(o.round_periods * kTwoPi / w_round, o.min_round_time, o.max_round_time);
    }
    rec.duration = round_time;
    // The round: a main part, then a tail over which the oscillators' state is sampled, so that
    // frequency, amplitude and phase are averages rather than instants (the error enters x
    // directly, and a noisy signal makes the instantaneous state jitter). The last few periods
    // (the short tail) give each oscillator's local frequency and phase; the pattern is read
    // over the whole tail, which, once a loop exists, is one pass of it: every sample of the
    // demonstration then weighs the same in the amplitudes and phases, as in a fit over all of
    // it, instead of the last few seconds the learning rate remembers.
    // Round 0 knows no period yet and its oscillators may still be moving: a short tail only.
    const double period_guess = round == 0 ? estimate.period : kTwoPi / fundamental_prev;
    const double short_tail = std::min(0.25 * round_time, std::max(3.0 * period_guess, 1.0));
    // A short loop (a few periods of a 2-5 s recording) is read over as many whole passes as
    // make up o.min_read_time, at most half the round: the amplitudes wander on the time scale
    // of the learning rate (seconds), and one 2 s pass does not average that out.
    // A loop longer than half the round (a long recording) is read over half the round.
    const double passes = std::min(std::ceil(o.min_read_time / loop_length), std::floor(0.5 * round_time / loop_length));
    const double read = passes >= 1.0 ? passes * loop_length : 0.5 * round_time;
    const double tail = round == 0 ? short_tail : std::max(short_tail, read);
    const double spacing = std::min(period_guess / 16.0, short_tail / 32.0);
    const int chunks = std::clamp(static_cast<int>(std::ceil(tail / spacing)), 32, 16384);
    // Whole steps only, so that the learner's clock and the replay stay together.
    const double chunk = std::max(1.0, std::round(tail / chunks / o.dt)) * o.dt;
    const double main_part = std::max(0.0, std::round((round_time - chunk * chunks) / o.dt)) * o.dt;
    round_time = main_part + chunk * chunks;
    rec.duration = round_time;
    BatchOptions bo;
    bo.duration = main_part;
    bo.dt = o.dt;
    // The assessment needs a history; record at least 100 times a round.
    bo.record_interval = o.record_interval > 0.0 ? std::min(o.record_interval, round_time / 100.0) : round_time / 100.0;
    bo.loop_start = loop_start;
    bo.loop_length = loop_length;
    bo.progress_interval = std::max(0.5, round_time / 50.0);
    ProgressFunction pf;
    if (progress)
      pf = [&](double done, double) { return progress(round, done, round_time, simulated + done); };
    std::string problem;
    r = integrate(learner, *cur, bo, &rec.history, pf, &problem);
    if (!ok(r)) return fail(r, "round " + std::to_string(round) + ": " + problem);
    std::vector<Complex> mean_phasor(static_cast<size_t>(M), 0.0);
    std::vector<double> mean_w(static_cast<size_t>(M), 0.0), tail_mean_w(static_cast<size_t>(M), 0.0);
    std::vector<std::vector<Complex>> samples(static_cast<size_t>(M));
    std::vector<double> sample_time;
    Eigen::VectorXd mean_offset = Eigen::VectorXd::Zero(C);
    const int short_count = std::clamp(static_cast<int>(std::lround(short_tail / chunk)), 2, chunks);
    const int j0 = chunks - short_count;  // first sample of the short tail
    BatchOptions to = bo;
    to.duration = chunk;
    to.record_interval = 0.0;
    for (int j = 0; j < chunks; ++j) {
      to.time_offset = bo.duration + j * chunk;
      r = integrate(learner, *cur, to, nullptr, {}, &problem);
      if (!ok(r)) return fail(r, "round " + std::to_string(round) + ": " + problem);
      sample_time.push_back(learner.time());
      mean_offset += learner.offset() / chunks;
      for (int i = 0; i < M; ++i) {
        const double A = learner.amplitude()[i] * std::hypot(learner.x()[i], learner.y()[i]);
        samples[static_cast<size_t>(i)].push_back(std::polar(1.0, learner.oscillator_phase(i)) * A);
        if (j >= j0) mean_w[static_cast<size_t>(i)] += learner.frequency()[i] / short_count;
        tail_mean_w[static_cast<size_t>(i)] += learner.frequency()[i] / chunks;
      }
    }
    // The frequency that matters is the speed of the oscillator's phase, which locks to the
    // signal; the state w_i differs from it by the integrator's error ((w dt)^2 for Euler).
    // Unwrap each phase against the advance w_i predicts and fit its slope over the short tail.
    const double t_end = learner.time();
    std::vector<double> loop_speed(static_cast<size_t>(M), 0.0);
    std::vector<std::vector<double>> unwrapped_phase(static_cast<size_t>(M));
    for (int i = 0; i < M; ++i) {
      const auto& z = samples[static_cast<size_t>(i)];
      auto& unwrapped = unwrapped_phase[static_cast<size_t>(i)];
      unwrapped.assign(static_cast<size_t>(chunks), std::arg(z[0]));
      double st = 0.0, sp = 0.0, stt = 0.0, stp = 0.0;
      for (int j = 0; j < chunks; ++j) {
        const size_t sj = static_cast<size_t>(j);
        if (j > 0) {
          const double dt_j = sample_time[sj] - sample_time[sj - 1];
          const double predicted = mean_w[static_cast<size_t>(i)] * dt_j;
          unwrapped[sj] = unwrapped[sj - 1] + predicted + wrap_pi(std::arg(z[sj]) - std::arg(z[sj - 1]) - predicted);
        }
        if (j < j0) continue;
        const double tj = sample_time[sj] - t_end;
        st += tj; sp += unwrapped[sj]; stt += tj * tj; stp += tj * unwrapped[sj];
      }
      const double n = static_cast<double>(short_count);
      const double den = n * stt - st * st;
      if (den > 0.0 && std::isfinite(den)) {
        const double speed = (n * stp - st * sp) / den;
        if (speed > 0.0 && std::abs(speed / mean_w[static_cast<size_t>(i)] - 1.0) < 0.2) {
          // A drifting tempo makes the oscillator follow the local frequency; the pattern
          // wants the mean over the demonstration: average the state over the last whole loop
          // (the tail, or else the history) and correct it by the integrator's ratio measured
          // in the short tail.
          double loop_mean = mean_w[static_cast<size_t>(i)];
          const Eigen::Index records = rec.history.time.size();
          if (chunk * chunks >= 0.9 * loop_length) {
            loop_mean = tail_mean_w[static_cast<size_t>(i)];
          } else if (records >= 2) {
            const double record_dt = (rec.history.time[records - 1] - rec.history.time[0]) / (records - 1);
            const Eigen::Index span = std::min<Eigen::Index>(records, static_cast<Eigen::Index>(std::ceil(loop_length / record_dt)));
            if (span * record_dt >= 0.9 * loop_length) loop_mean = rec.history.frequency.col(i).tail(span).mean();
          }
          const double mean_w_tail = mean_w[static_cast<size_t>(i)];
          mean_w[static_cast<size_t>(i)] = speed;  // for the phase average below (local speed)
          loop_speed[static_cast<size_t>(i)] = loop_mean * speed / mean_w_tail;
        } else {
          loop_speed[static_cast<size_t>(i)] = mean_w[static_cast<size_t>(i)];
        }
      }
      for (int j = j0; j < chunks; ++j)
        mean_phasor[static_cast<size_t>(i)] += z[static_cast<size_t>(j)] *
            std::polar(1.0, mean_w[static_cast<size_t>(i)] * (t_end - sample_time[static_cast<size_t>(j)])) / n;
    }
    if (progress && !progress(round, round_time, round_time, simulated + round_time))
      return fail(Result::Cancelled, "cancelled by the progress callback");
    simulated += round_time;
    offset_prev = mean_offset;
    for (Eigen::Index k = 0; k < rec.history.time.size(); ++k) rec.history.time[k] += rec.start_time;

    // ---- Assess ------------------------------------------------------------------------
    std::vector<std::vector<Peak>> peaks(static_cast<size_t>(C));
    for (int c = 0; c < C; ++c) {
      std::vector<Peak> raw;
      for (int i = learner.channel_begin(c); i < learner.channel_begin(c) + learner.channel_size(c); ++i) {
        const Complex z = mean_phasor[static_cast<size_t>(i)];
        const double w_i = loop_speed[static_cast<size_t>(i)];
        if (w_i > 0.0) raw.push_back({w_i, std::abs(z), std::arg(z), 0, {i}});
      }
      peaks[static_cast<size_t>(c)] = merge_and_prune(raw, o.merge_tolerance, o.prune_amplitude);
    }
    const double ceiling_guess = o.harmonic_ceiling > 0.0 ? o.harmonic_ceiling : nyquist_quarter;
    // A rhythm must repeat at least twice in the recording; below that, multiples of the loop's
    // own frequency 1/D (which replaying the recording creates) would pass for a fundamental.
    double lowest = std::max(o.band_low, 2.0 * kTwoPi / D);
    if (round == 0) lowest = std::max(lowest, slowest0 * (1.0 - 0.25));
    double wf = lowest < o.band_high
                    ? find_fundamental(peaks, weight, lowest, o.band_high, ceiling_guess, o.integer_tolerance)
                    : 0.0;
    // The replayed loop is periodic: every frequency the oscillators can lock to is a multiple of
    // 2 pi / loop_length, and a fundamental that fits the loop n times is n 2 pi / loop_length.
    // The oscillators' reading at the end of the round is the local tempo there (a person's
    // tempo drifts within the loop); the loop's mean is the one the pattern wants, and the one
    // the next splice must start from, or each round's loop shortens or lengthens by the drift.
    if (wf > 0.0) {
      const double in_loop = loop_length * wf / kTwoPi;
      const double whole = std::round(in_loop);
      if (whole >= 1.0 && std::abs(in_loop - whole) <= o.loop_snap) wf = whole * kTwoPi / loop_length;
    }
    rec.fundamental = wf;
    rec.frequencies.assign(static_cast<size_t>(C), {});
    rec.amplitudes.assign(static_cast<size_t>(C), {});
    rec.harmonics.assign(static_cast<size_t>(C), {});
    for (int c = 0; c < C; ++c)
      for (const Peak& pk : peaks[static_cast<size_t>(c)]) {
        rec.frequencies[static_cast<size_t>(c)].push_back(pk.w);
        rec.amplitudes[static_cast<size_t>(c)].push_back(pk.A * norm.scale[c]);
        rec.harmonics[static_cast<size_t>(c)].push_back(pk.harmonic);
      }
    if (!(wf > 0.0)) {
      rec.error = 1.0;
      rec.channel_error.assign(static_cast<size_t>(C), 1.0);
      if (round == 0 || !best_pattern) {
        round_pattern.push_back(nullptr);
        round_periodicity.push_back(0.0);
        rec.decision = "stop: no periodic component found";
        result->rounds.push_back(std::move(rec));
        return fail(Result::NoRhythm, "no periodic component found: the oscillators found no frequency in the "
                                      "band of which the learned components are multiples");
      }
      rec.decision = "stop: the fundamental was lost";
      round_pattern.push_back(nullptr);
      round_periodicity.push_back(0.0);
      result->rounds.push_back(std::move(rec));
      break;
    }
    const double period = kTwoPi / wf;
    const double ceiling = o.harmonic_ceiling > 0.0 ? o.harmonic_ceiling : std::min(12.0 * wf, nyquist_quarter);
    if (D < 2.0 * period * (1.0 - 1e-9)) {
      rec.decision = "stop: recording too short";
      result->rounds.push_back(std::move(rec));
      return fail(Result::TooShort, "the recording lasts " + fmt(D, 4) + " s, which holds only " +
                                        periods_text(D / period) + " periods of the " + fmt(wf / kTwoPi) +
                                        " Hz rhythm the oscillators found; at least two are needed");
    }

    // Periodicity of the demonstration itself at one period: a ramp or noise is not a rhythm.
    const double rec_periodicity = periodicity(*cur, norm, active, weight, wf);

    // Phase convention: at the end of the round the fundamental has the phase of the strongest
    // k = 1 component, which then has a phase of about 0 in the pattern.
    double phi_end = 0.0, strongest = -1.0;
    int strongest_channel = ref_channel;
    for (int c = 0; c < C; ++c)
      for (const Peak& pk : peaks[static_cast<size_t>(c)])
        if (pk.harmonic == 1 && pk.A > strongest) {
          strongest = pk.A;
          phi_end = pk.th;
          strongest_channel = c;
        }
    if (strongest < 0.0) {  // missing fundamental: anchor on the reference oscillator's phase
      const double w_ref = learner.frequency()[learner.reference_index()];
      const long k_ref = std::max(1L, std::lround(w_ref / wf));
      phi_end = learner.oscillator_phase(learner.reference_index()) / static_cast<double>(k_ref);
    }
    // The phase of the fundamental at every sample of the tail, from the oscillator that knows it
    // best: the strongest (the phase of the k-th harmonic over k wanders as the noise over its
    // amplitude times k). Each component's phase is read against it, as phi_i = k theta - theta_i
    // of the coupled network, so that the relations between components and channels are
    // averaged over the whole tail even where the tempo wanders.
    int clock = -1, clock_k = 1;
    double clock_weight = -1.0;
    for (int c = 0; c < C; ++c)
      for (const Peak& pk : peaks[static_cast<size_t>(c)]) {
        if (pk.harmonic < 1) continue;
        for (int i : pk.oscillators) {
          const double A = std::abs(mean_phasor[static_cast<size_t>(i)]) * pk.harmonic;
          if (weight[c] * A * A > clock_weight) {
            clock_weight = weight[c] * A * A;
            clock = i;
            clock_k = pk.harmonic;
          }
        }
      }
    std::vector<double> fundamental_phase(static_cast<size_t>(chunks), phi_end);
    if (clock >= 0) {
      const auto& u = unwrapped_phase[static_cast<size_t>(clock)];
      for (int j = 0; j < chunks; ++j)
        fundamental_phase[static_cast<size_t>(j)] += (u[static_cast<size_t>(j)] - u.back()) / clock_k;
    }
    auto read_component = [&](const Peak& pk) {
      Complex z = 0.0;
      for (int i : pk.oscillators)
        for (int j = 0; j < chunks; ++j)
          z += samples[static_cast<size_t>(i)][static_cast<size_t>(j)] *
               std::polar(1.0, -pk.harmonic * fundamental_phase[static_cast<size_t>(j)]);
      return z / static_cast<double>(chunks);
    };

    // Frozen pattern of this round, in normalised units, and its error over the loop window.
    std::vector<Channel> channels(static_cast<size_t>(C));
    for (int c = 0; c < C; ++c) {
      Channel& ch = channels[static_cast<size_t>(c)];
      ch.name = names[static_cast<size_t>(c)];
      ch.offset = norm.mean[c] + norm.scale[c] * mean_offset[c];
      std::vector<std::pair<int, Complex>> sum;
      for (const Peak& pk : peaks[static_cast<size_t>(c)]) {
        if (pk.harmonic < 1 || pk.harmonic * wf > ceiling * 1.05) continue;
        auto it = std::find_if(sum.begin(), sum.end(), [&](const auto& e) { return e.first == pk.harmonic; });
        const Complex z = read_component(pk) * norm.scale[c];
        if (it == sum.end()) sum.emplace_back(pk.harmonic, z);
        else it->second += z;
      }
      std::sort(sum.begin(), sum.end(), [](const auto& l, const auto& rr) { return l.first < rr.first; });
      for (const auto& [k, z] : sum)
        if (std::abs(z) > 0.0) ch.components.push_back({k, std::abs(z), wrap_pi(std::arg(z))});
    }
    auto pattern = std::make_shared<const Pattern>(wf, channels, "{}");

    // The frozen pattern is anchored at the end of the round; compare it with the last few
    // periods the oscillators saw, so that a small frequency error does not masquerade as a
    // waveform error (DESIGN.md, "Measuring how well a pattern was learned").
    const double grid_rate = std::max(20.0, 4.0 * ceiling / kTwoPi);
    const double window = std::min(loop_length, std::max(3.0 * period, 0.25 * loop_length));
    const int n = std::clamp(static_cast<int>(std::ceil(window * grid_rate)), 64, 40000);
    const double step = window / n;
    const double u_end = std::fmod(round_time, loop_length);  // loop time at the end of the round
    Eigen::MatrixXd demo(C, n);
    Eigen::MatrixXd residual = Eigen::MatrixXd::Zero(C, n);
    Eigen::VectorXd phase(n);
    // The loop window on a uniform grid, shared by the residual and the waveform error. Both read
    // it by linear interpolation, which at 4 points per period of the highest harmonic alone
    // would cost several % of that harmonic: the grid is four times finer.
    const Eigen::MatrixXd full = resample(*cur, norm, loop_start, loop_length,
                                          std::clamp(static_cast<int>(std::ceil(loop_length * 4.0 * grid_rate)), 64, 400000));
    const int nf = static_cast<int>(full.cols());
    {
      // Samples at loop times u_end - window .. u_end (wrapping around the loop).
      for (int j = 0; j < n; ++j) {
        const double back = window - j * step;  // seconds before the end of the round
        double u = std::fmod(u_end - back + 2.0 * loop_length, loop_length);
        const double pos = u / loop_length * nf;
        const int i0 = static_cast<int>(std::floor(pos)) % nf;
        const int i1 = (i0 + 1) % nf;
        const double frac = pos - std::floor(pos);
        demo.col(j) = full.col(i0) + frac * (full.col(i1) - full.col(i0));
        phase[j] = phi_end - wf * back;
      }
    }
    for (int c : active)
      for (int j = 0; j < n; ++j)
        residual(c, j) = demo(c, j) - (pattern->evaluate(c, phase[j]) - norm.mean[c]) / norm.scale[c];
    rec.channel_error.assign(static_cast<size_t>(C), 0.0);
    rec.error = round_waveform_error(*pattern, norm, active, weight, full, loop_length, u_end, period, 5,
                                     &rec.channel_error);
    // The same against the mean of every period of the loop: far less noise in the reference,
    // but a wrong period averages the components it does not fit out of it, so it serves only
    // to choose between rounds that agree on the fundamental (see "The kept round").
    rec.loop_error = round_waveform_error(*pattern, norm, active, weight, full, loop_length, u_end, period, 1 << 20,
                                          nullptr);

    best_pattern = pattern;  // any pattern, for the checks below; the kept one is chosen at the end
    round_pattern.push_back(pattern);
    round_periodicity.push_back(rec_periodicity);

    // ---- Re-suggest ----------------------------------------------------------------------
    const bool stable = fundamental_prev > 0.0 && std::abs(wf / fundamental_prev - 1.0) < 0.005;
    std::vector<std::vector<Suggestion>> next(static_cast<size_t>(C));
    int additions = 0;
    int retuned = 0;  // survivors that start the next round far (> 0.5 %) from their k w_f
    for (int c : active) {
      auto& out = next[static_cast<size_t>(c)];
      const int kmax = static_cast<int>(ceiling / wf * 1.05) + 1;
      std::vector<bool> have(static_cast<size_t>(kmax + 1), false);
      // Survivors: one oscillator per harmonic (components of one harmonic summed as phasors),
      // warm-started at their learned amplitude and phase, and at their learned frequency until
      // the fundamental has settled; after that at k w_f, which pools the estimate of every
      // component: a weak harmonic adapts its frequency slowly, and an oscillator detuned from
      // its component locks to it with a phase lag (detuning over coupling strength).
      for (int k = 1; k <= kmax; ++k) {
        Complex z = 0.0;
        double wsum = 0.0, asum = 0.0;
        for (const Peak& pk : peaks[static_cast<size_t>(c)])
          if (pk.harmonic == k) {
            z += std::polar(pk.A, pk.th);
            wsum += pk.A * pk.w;
            asum += pk.A;
          }
        if (asum <= 0.0 || k * wf > ceiling * 1.05) continue;
        have[static_cast<size_t>(k)] = true;
        if (stable && std::abs(wsum / asum / (k * wf) - 1.0) > 0.005) ++retuned;
        out.push_back({stable ? k * wf : wsum / asum, std::abs(z), std::arg(z), k});
      }
      // Residual at each missing harmonic, strongest first.
      std::vector<std::pair<double, Suggestion>> candidates;
      const Eigen::VectorXd res = residual.row(c).transpose();
      for (int k = 1; k * wf <= ceiling * 1.0001; ++k) {
        if (static_cast<size_t>(k) < have.size() && have[static_cast<size_t>(k)]) continue;
        Complex acc = 0.0;
        for (int j = 0; j < n; ++j) acc += res[j] * std::polar(1.0, -k * phase[j]);
        acc *= 2.0 / n;
        const double A = std::abs(acc);
        if (A >= o.residual_threshold)
          candidates.push_back({A, {k * wf, A, k * phi_end + std::arg(acc) + kPi / 2.0, k}});
      }
      // Residual energy away from the harmonics (a wrong fundamental, or a missed component).
      if (rec.error > o.tolerance) {
        const double dw = kTwoPi / (2.0 * loop_length);
        double best_A = 0.0, best_w = 0.0;
        Complex best_z = 0.0;
        for (double f = o.band_low; f <= ceiling; f += dw) {
          // Away from the harmonics (within the tolerance of the fundamental test) and from
          // every oscillator of the channel: those are covered above.
          const double kf = f / wf;
          const double kr = std::max(1.0, std::round(kf));
          if (std::abs(kf - kr) <= std::max(o.integer_tolerance * kr, 3.0 * dw / wf)) continue;
          bool near = false;
          for (const Suggestion& g : out) near = near || std::abs(f - g.w) <= std::max(3.0 * dw, 2.0 * o.merge_tolerance * g.w);
          if (near) continue;
          const Complex z = projection(res, f, 0.0, step);
          if (std::abs(z) > best_A) {
            best_A = std::abs(z);
            best_w = f;
            best_z = z;
          }
        }
        if (best_A >= 2.0 * o.residual_threshold) {
          const double th = std::arg(best_z) + kPi / 2.0 + best_w * window;
          candidates.push_back({best_A, {best_w, best_A, th, 0}});
        }
      }
      std::sort(candidates.begin(), candidates.end(), [](const auto& l, const auto& rr) { return l.first > rr.first; });
      for (const auto& cand : candidates) {
        if (static_cast<int>(out.size()) >= o.max_oscillators) break;
        out.push_back(cand.second);
        ++additions;
      }
    }
    // Reference: the strongest k = 1 component, or a new zero-amplitude oscillator at w_f.
    int next_ref_channel = strongest > 0.0 ? strongest_channel : ref_channel;
    int next_ref_slot = -1;
    {
      auto& list = next[static_cast<size_t>(next_ref_channel)];
      for (size_t i = 0; i < list.size(); ++i)
        if (list[i].harmonic == 1) next_ref_slot = static_cast<int>(i);
      if (next_ref_slot < 0) {
        list.insert(list.begin(), {wf, 0.0, phi_end, 1});
        next_ref_slot = 0;
      }
    }

    // ---- Tempo ---------------------------------------------------------------------------
    // A person's tempo drifts. The oscillators follow the local frequency, the harmonics of a
    // drifting fundamental smear over several oscillators, and the pattern wants the mean tempo
    // and the shape of one cycle. Align the round's cycle with the demonstration window by
    // window; when the tracked phase strays from a straight line by more than 0.25 rad and a
    // copy of the demonstration resampled to a constant tempo repeats itself better, the next
    // rounds learn that copy (its period is the mean one). Each round re-tracks the original
    // with its own, better cycle.
    std::vector<double> next_times, next_values;
    double next_phase0 = 0.0, next_slope = 0.0;
    bool back_to_original = false;
    const bool switch_signal = propose_constant_tempo(taught, norm, active, weight, *pattern, wf, rec_periodicity, warped,
                                                      &rec.tempo_deviation, &next_times, &next_values, &next_phase0,
                                                      &next_slope, &back_to_original);
    const bool improving = rec.error < 0.95 * error_prev;
    // Oscillators that converged to one frequency share its component, each with a part that
    // wanders; the merged pool learns it cleanly in one more round before the loop may stop.
    int merged = 0;
    for (const auto& list : peaks)
      for (const Peak& pk : list)
        if (pk.harmonic >= 1) merged += static_cast<int>(pk.oscillators.size()) - 1;
    std::ostringstream why;
    if (round + 1 >= o.max_rounds) {
      why << "stop: round budget spent (" << o.max_rounds << " rounds)";
    } else if (rec.error <= o.tolerance && stable && !switch_signal && merged == 0) {
      why << "stop: error " << fmt(rec.error, 3) << " <= tolerance with a stable fundamental";
    } else if (stable && additions == 0 && retuned == 0 && !improving && !switch_signal) {
      why << "stop: no further improvement";
    } else {
      why << "next round:";
      if (round == 0) why << " first estimate of the fundamental " << fmt(wf / kTwoPi) << " Hz;";
      else if (!stable) why << " fundamental moved to " << fmt(wf / kTwoPi) << " Hz;";
      if (rec.error > o.tolerance) why << " error " << fmt(rec.error, 3) << " above tolerance;";
      if (additions > 0) why << " " << additions << " oscillator(s) suggested where the residual holds energy;";
      if (merged > 0) why << " " << merged << " oscillator(s) merged into another at the same frequency;";
      if (retuned > 0) why << " " << retuned << " oscillator(s) restarted at their harmonic of the fundamental;";
      if (switch_signal && back_to_original)
        why << " the beat is steady (phase within " << fmt(rec.tempo_deviation, 2)
            << " rad of it): back to the demonstration itself;";
      else if (switch_signal)
        why << " tempo drifts (phase up to " << fmt(rec.tempo_deviation, 2)
            << " rad off a steady beat): demonstration resampled to its mean tempo;";
      why << " loop spliced at a whole number of periods";
    }
    rec.decision = why.str();
    const bool stop = rec.decision.rfind("stop", 0) == 0;
    result->rounds.push_back(std::move(rec));
    if (stop) break;

    if (switch_signal && back_to_original) {
      cur = &taught;
      warped = false;
    } else if (switch_signal) {
      warp_times.swap(next_times);
      warp_values.swap(next_values);
      warped_view = SignalView{warp_times.data(), warp_values.data(), static_cast<int>(warp_times.size()), C};
      warp_slopes.resize(warp_values.size());
      spline_slopes(warped_view, warp_slopes.data());
      warped_view.slopes = warp_slopes.data();
      cur = &warped_view;
      warped = true;
    }
    splice_loop(*cur, norm, period, fs, &loop_start, &loop_length);
    // Phases of the suggestions refer to the end of this round; the next round replays the loop
    // from its start, so advance them to the phase the signal has there.
    // On a new signal (a tempo-corrected copy), the cycle's phase at the new loop start is the
    // tracked one (the copy's phase grows at the mean rate from phase0).
    if (switch_signal) {
      const double advance = next_phase0 + next_slope * loop_start - phi_end;
      for (int c = 0; c < C; ++c)
        for (Suggestion& g : next[static_cast<size_t>(c)])
          g.th = wrap_pi(g.th + (g.harmonic > 0 ? g.harmonic : g.w / wf) * advance);
    } else {
      const double u_next = loop_start;  // loop time at the start of the next round
      const double u_now = std::fmod(round_time, result->rounds.back().loop_length) + result->rounds.back().loop_start;
      const double shift = u_next - u_now;  // seconds from now to the matching point of the signal
      for (int c = 0; c < C; ++c)
        for (Suggestion& g : next[static_cast<size_t>(c)]) g.th = wrap_pi(g.th + g.w * shift);
    }

    suggest = std::move(next);
    ref_channel = next_ref_channel;
    ref_slot = next_ref_slot;
    fundamental_stable = stable;
    fundamental_prev = wf;
    error_prev = result->rounds.back().error;
  }

  // The kept round: the lowest waveform error among the rounds whose fundamental the next
  // round confirmed (within 0.5 %), and the last round with a fundamental. The waveform error
  // does not see a frequency error, so a round whose fundamental was still moving is not
  // taken for its shape alone; on a tie (2 %) the later round wins. On a steady beat (or a copy
  // resampled to one) the error here is the one against every period of the loop: against the
  // last five, round 0 (read over the last three periods) looked better than it was, by the
  // noise it had learned there. A drifting beat smears the mean of every period.
  {
    const int n = static_cast<int>(round_pattern.size());
    int last = -1;
    for (int r = 0; r < n; ++r)
      if (round_pattern[static_cast<size_t>(r)]) last = r;
    int chosen = last;
    auto err = [&](int r) {
      const RslRound& rr = result->rounds[static_cast<size_t>(r)];
      return rr.tempo_warped || rr.tempo_deviation <= kSteadyBeat ? rr.loop_error : rr.error;
    };
    double best = last >= 0 ? err(last) : 1e300;
    for (int r = last - 1; r >= 0; --r) {
      if (!round_pattern[static_cast<size_t>(r)] || !round_pattern[static_cast<size_t>(r + 1)]) continue;
      const double f = round_pattern[static_cast<size_t>(r)]->fundamental();
      const double next_f = round_pattern[static_cast<size_t>(r + 1)]->fundamental();
      const double e = err(r);
      if (std::abs(f / next_f - 1.0) < 0.005 && e < best / 1.02) {
        best = e;
        chosen = r;
      }
    }
    best_pattern = round_pattern[static_cast<size_t>(chosen)];
    result->best_round = chosen;
    result->periodicity = round_periodicity[static_cast<size_t>(chosen)];
  }
  if (result->periodicity < o.min_periodicity) {
    const double period = kTwoPi / best_pattern->fundamental();
    return fail(Result::NoRhythm, "no periodic component found: over the joints that carry it (" + carried +
                                      "), the recording resembles itself one period (" + fmt(period, 3) +
                                      " s) later by only " + fmt(100.0 * std::clamp(result->periodicity, 0.0, 1.0), 3) +
                                      " %");
  }

  // Provenance: the caller's object plus the log of the rounds.
  nlohmann::json prov = nlohmann::json::parse(provenance, nullptr, false);
  if (prov.is_discarded() || !prov.is_object()) prov = nlohmann::json::object();
  nlohmann::json log = nlohmann::json::array();
  for (const RslRound& rr : result->rounds) {
    nlohmann::json e;
    e["round"] = rr.index;
    e["simulated_time"] = rr.duration;
    e["loop"] = {rr.loop_start, rr.loop_length};
    e["oscillators"] = nlohmann::json::array();
    for (const auto& f : rr.start_frequencies) e["oscillators"].push_back(f.size());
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
    e["decision"] = rr.decision;
    log.push_back(e);
  }
  prov["method"] = "rsl";
  prov["estimate"] = {{"period", estimate.period},
                      {"strength", estimate.strength},
                      {"share", estimate.share},
                      {"cycles", estimate.cycles},
                      {"channel_periodicity", estimate.channel_periodicity},
                      {"channel_weight", estimate.channel_weight}};
  prov["rounds"] = log;
  prov["best_round"] = result->best_round;
  prov["periodicity"] = result->periodicity;
  result->simulated_time = simulated;
  result->pattern = std::make_shared<const Pattern>(best_pattern->fundamental(), best_pattern->all_channels(),
                                                    prov.dump());
  return Result::Ok;
}

}  // namespace pcpg
