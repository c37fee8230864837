#include "pcpg/metrics.hpp"

#include <algorithm>
#include <cmath>
#include <sstream>

#include <Eigen/Cholesky>

#include "golden.hpp"
#include "pcpg/math.hpp"
#include "tempo.hpp"

namespace pcpg {
namespace {

/// Indices i in [lo, hi] of local maxima of a whose rise above the lowest value of a[0..i] is at
/// least `prominence`.
std::vector<int> prominent_peaks(const std::vector<double>& a, int lo, int hi, double prominence) {
  std::vector<int> out;
  if (a.size() < 3) return out;
  hi = std::min(hi, static_cast<int>(a.size()) - 2);
  double low = a[0];
  for (int i = 1; i <= hi; ++i) {
    low = std::min(low, a[static_cast<size_t>(i)]);
    if (i < lo) continue;
    const double v = a[static_cast<size_t>(i)];
    if (v > a[static_cast<size_t>(i - 1)] && v >= a[static_cast<size_t>(i + 1)] && v - low >= prominence)
      out.push_back(i);
  }
  return out;
}

/// Vertex of the parabola through a[i-1], a[i], a[i+1] (a lag in grid steps).
double refine(const std::vector<double>& a, int i) {
  const double y0 = a[static_cast<size_t>(i - 1)], y1 = a[static_cast<size_t>(i)], y2 = a[static_cast<size_t>(i + 1)];
  const double den = y0 - 2.0 * y1 + y2;
  return i + (den < 0.0 ? std::clamp(0.5 * (y0 - y2) / den, -0.5, 0.5) : 0.0);
}

double at_lag(const std::vector<double>& a, double lag) {
  const int i = static_cast<int>(std::floor(lag));
  if (i < 0) return a.front();
  if (i + 1 >= static_cast<int>(a.size())) return a.back();
  const double f = lag - i;
  return (1.0 - f) * a[static_cast<size_t>(i)] + f * a[static_cast<size_t>(i + 1)];
}

/// How clearly a repeats at lag (grid steps): its value there (clamped to [0, 1]) times its rise
/// above the lowest value at shorter lags (clamped to [0, 1]). A slow drift or a random walk
/// decays monotonically, so its autocorrelation is high at short lags without any rise; a rhythm
/// dips between 0 and its period (to -1 for a sine) and rises again.
double repeat_quality(const std::vector<double>& a, double lag) {
  const int top = std::min(static_cast<int>(std::floor(lag)), static_cast<int>(a.size()) - 1);
  double low = a[0];
  for (int i = 1; i <= top; ++i) low = std::min(low, a[static_cast<size_t>(i)]);
  const double v = at_lag(a, lag);
  return std::clamp(v, 0.0, 1.0) * std::clamp(v - low, 0.0, 1.0);
}

/// Sum over channels (weighted) of the residual of a least-squares fit of `harmonics` harmonics
/// of w (and a constant) to the rows of g, sampled every h seconds.
double fit_residual(const Eigen::MatrixXd& g, const Eigen::VectorXd& weight, double h, double w, int harmonics) {
  const int n = static_cast<int>(g.cols());
  const int m = 2 * harmonics + 1;
  Eigen::MatrixXd a(n, m);
  for (int j = 0; j < n; ++j) {
    a(j, 0) = 1.0;
    for (int k = 1; k <= harmonics; ++k) {
      a(j, 2 * k - 1) = std::cos(k * w * j * h);
      a(j, 2 * k) = std::sin(k * w * j * h);
    }
  }
  Eigen::MatrixXd gram = a.transpose() * a;
  gram.diagonal().array() += 1e-12 * gram.trace() / m;
  const Eigen::LDLT<Eigen::MatrixXd> ldlt(gram);
  double total = 0.0;
  for (Eigen::Index c = 0; c < g.rows(); ++c) {
    if (!(weight[c] > 0.0)) continue;
    const Eigen::VectorXd y = g.row(c).transpose();
    const Eigen::VectorXd b = a.transpose() * y;
    total += weight[c] * std::max(0.0, y.squaredNorm() - b.dot(ldlt.solve(b)));
  }
  return total;
}

}  // namespace

PeriodEstimate estimate_period(const SignalView& s, const PeriodOptions& o) {
  PeriodEstimate e;
  std::string problem;
  if (!ok(validate(s, &problem))) {
    e.reason = problem;
    return e;
  }
  if (!(o.band_low > 0.0) || !(o.band_high > o.band_low) || !std::isfinite(o.band_high) ||
      !(o.near_highest > 0.0 && o.near_highest <= 1.0) || !(o.max_lag_fraction > 0.0 && o.max_lag_fraction < 1.0) ||
      !(o.points_per_fastest_period >= 2.0) || !(o.min_prominence >= 0.0)) {
    e.reason = "period options: need 0 < band_low < band_high, 0 < near_highest <= 1, 0 < max_lag_fraction < 1, "
               "points_per_fastest_period >= 2, min_prominence >= 0";
    return e;
  }
  const int C = s.channels;
  const double D = s.duration();
  e.duration = D;
  e.channel_periodicity.assign(static_cast<size_t>(C), 0.0);
  e.channel_weight.assign(static_cast<size_t>(C), 0.0);
  const Normalization norm = compute_normalization(s);
  std::vector<int> active;
  for (int c = 0; c < C; ++c)
    if (!norm.constant[c]) active.push_back(c);
  if (active.empty()) {
    e.reason = "every channel is constant";
    return e;
  }
  // The grid: the recording's own mean interval, or coarser when that is far finer than the
  // fastest rhythm of the band needs (a 480 Hz capture).
  const double fs = (s.samples - 1) / D;
  const double rate = std::min(fs, o.points_per_fastest_period * o.band_high / kTwoPi);
  const int n = std::clamp(static_cast<int>(std::floor(D * rate)) + 1, 4, 1 << 18);
  const double h = D / n;
  e.lag_step = h;
  const int lag_lo = std::max(1, static_cast<int>(std::floor(kTwoPi / o.band_high / h)));
  const int lag_band = static_cast<int>(std::ceil(kTwoPi / o.band_low / h));
  const int lag_half = std::min(lag_band, n / 2);
  const int lag_max = std::min(lag_band, static_cast<int>(std::floor(o.max_lag_fraction * n)));
  if (lag_max < lag_lo + 1) {
    std::ostringstream why;
    why << "the recording lasts " << D << " s, too short to repeat even the fastest rhythm of the band ("
        << o.band_high / kTwoPi << " Hz)";
    e.reason = why.str();
    return e;
  }
  const Eigen::MatrixXd g = detail::resample(s, norm, 0.0, D, n);
  // Normalised, unbiased autocorrelation of every moving channel, lags 0 .. lag_max + 1.
  const int lags = lag_max + 2;
  std::vector<std::vector<double>> r(static_cast<size_t>(C));
  Eigen::VectorXd motion = Eigen::VectorXd::Zero(C);
  for (int c : active) motion[c] = norm.scale[c] * norm.scale[c];
  motion /= motion.maxCoeff();
  for (int c : active) {
    const Eigen::VectorXd z = g.row(c).transpose().array() - g.row(c).mean();
    const double var = z.squaredNorm() / n;
    auto& rc = r[static_cast<size_t>(c)];
    rc.assign(static_cast<size_t>(lags), 0.0);
    if (!(var > 0.0)) continue;
    for (int L = 0; L < lags && L < n; ++L)
      rc[static_cast<size_t>(L)] = z.head(n - L).dot(z.tail(n - L)) / (n - L) / var;
  }
  // Each channel's own periodicity: its highest prominent peak over the lags that hold two
  // periods (or, failing that, over all examined lags).
  Eigen::VectorXd weight = Eigen::VectorXd::Zero(C);
  for (int c : active) {
    const auto& rc = r[static_cast<size_t>(c)];
    std::vector<int> pk = prominent_peaks(rc, lag_lo, lag_half, o.min_prominence);
    if (pk.empty()) pk = prominent_peaks(rc, lag_lo, lag_max, o.min_prominence);
    double best = 0.0;
    for (int i : pk) best = std::max(best, repeat_quality(rc, i));
    weight[c] = motion[c] * best * best;
  }
  // When no joint repeats itself, the joints are combined by their motion alone: the curve then
  // shows why nothing was found (a report plots it).
  const bool repeats = weight.sum() > 0.0;
  if (!repeats) weight = motion;
  std::vector<double> comb(static_cast<size_t>(lags), 0.0);
  for (int c : active)
    for (int L = 0; L < lags; ++L) comb[static_cast<size_t>(L)] += weight[c] * r[static_cast<size_t>(c)][static_cast<size_t>(L)];
  for (double& v : comb) v /= weight.sum();
  e.acf = comb;
  if (!repeats) {
    e.reason = "no joint's motion repeats itself within the band";
    return e;
  }
  // The period: among the lags that hold two periods first; only when nothing repeats there,
  // among longer lags (a rhythm too slow for the recording).
  int chosen = -1;
  for (int hi : {lag_half, lag_max}) {
    const std::vector<int> pk = prominent_peaks(comb, lag_lo, hi, o.min_prominence);
    double best = 0.0;
    for (int i : pk) best = std::max(best, comb[static_cast<size_t>(i)]);
    if (!(best > 0.0)) continue;
    for (int i : pk)
      if (comb[static_cast<size_t>(i)] >= o.near_highest * best) {
        chosen = i;
        break;
      }
    if (chosen >= 0) break;
  }
  if (chosen < 0) {
    e.reason = "the motion does not repeat itself within the band";
    return e;
  }
  double lag = refine(comb, chosen);
  // The autocorrelation's peak is good to a fraction of a grid step over a few periods; the
  // period is refined by the frequency whose least-squares Fourier fit leaves the smallest
  // residual over the whole recording (within refine_range of the peak), the joints weighted by
  // how much they carry the rhythm there. A short recording gains most: its peak is broad.
  // How much each channel carries a repetition at `at` (grid steps): motion times repeat quality
  // squared (not normalised).
  const auto carrying = [&](double at) {
    Eigen::VectorXd w = Eigen::VectorXd::Zero(C);
    for (int c : active) {
      const double q = repeat_quality(r[static_cast<size_t>(c)], at);
      w[c] = motion[c] * q * q;
    }
    return w;
  };
  if (o.refine_range > 0.0 && o.fit_harmonics >= 1) {
    const Eigen::VectorXd fit_weight = carrying(lag);
    // At most ~8192 samples: a long recording is decimated for the fit.
    const int stride = std::max(1, (n + 8191) / 8192);
    const Eigen::Index kept = (n + stride - 1) / stride;
    Eigen::MatrixXd sub(C, kept);
    for (Eigen::Index j = 0; j < kept; ++j) sub.col(j) = g.col(j * stride);
    const double hs = h * stride;
    const double w0 = kTwoPi / (lag * h);
    const int harmonics = std::clamp(static_cast<int>(std::floor(0.9 * kPi / (hs * w0 * (1.0 + o.refine_range)))), 1,
                                     o.fit_harmonics);
    const int points = 61;
    const auto grid = [&](int i) { return w0 * (1.0 - o.refine_range + 2.0 * o.refine_range * i / (points - 1)); };
    int best = 0;
    double best_cost = 1e300;
    for (int i = 0; i < points; ++i) {
      const double cost = fit_residual(sub, fit_weight, hs, grid(i), harmonics);
      if (cost < best_cost) {
        best_cost = cost;
        best = i;
      }
    }
    // A minimum at the edge of the range is no refinement: the fit prefers another period.
    if (best > 0 && best < points - 1) {
      const double w = detail::golden_section_min(
          [&](double ww) { return fit_residual(sub, fit_weight, hs, ww, harmonics); }, grid(best - 1), grid(best + 1),
          1e-9 * w0);
      lag = kTwoPi / w / h;
    }
  }
  e.found = true;
  e.period = lag * h;
  e.cycles = D / e.period;
  e.strength = std::clamp(at_lag(comb, lag), -1.0, 1.0);
  double repeated = 0.0, total = 0.0;
  for (int c : active) {
    const auto& rc = r[static_cast<size_t>(c)];
    e.channel_periodicity[static_cast<size_t>(c)] = std::clamp(at_lag(rc, lag), -1.0, 1.0);
    repeated += motion[c] * repeat_quality(rc, lag);
    total += motion[c];
  }
  e.share = total > 0.0 ? std::clamp(repeated / total, 0.0, 1.0) : 0.0;
  Eigen::VectorXd carry = carrying(lag);
  if (carry.maxCoeff() > 0.0) carry /= carry.maxCoeff();
  for (int c = 0; c < C; ++c) {
    e.channel_weight[static_cast<size_t>(c)] = carry[c];
    if (carry[c] >= o.carrier_weight) e.carriers.push_back(c);
  }
  std::stable_sort(e.carriers.begin(), e.carriers.end(), [&](int a, int b) { return carry[a] > carry[b]; });
  return e;
}

std::vector<double> repeat_error(const double* values, int samples, int channels, int lag, const double* weight,
                                 const double* variance) {
  std::vector<double> out;
  if (lag < 1 || lag >= samples || channels < 1) return out;
  double den = 0.0;
  for (int c = 0; c < channels; ++c) den += weight[c] * 2.0 * variance[c];
  if (!(den > 0.0)) return out;
  out.assign(static_cast<size_t>(samples - lag), 0.0);
  for (int t = 0; t + lag < samples; ++t) {
    const double* a = values + static_cast<size_t>(t) * static_cast<size_t>(channels);
    const double* b = a + static_cast<size_t>(lag) * static_cast<size_t>(channels);
    double sum = 0.0;
    for (int c = 0; c < channels; ++c)
      if (weight[c] != 0.0) sum += weight[c] * (b[c] - a[c]) * (b[c] - a[c]);
    out[static_cast<size_t>(t)] = sum / den;
  }
  return out;
}

Result cycle_error(const Pattern& pattern, const Eigen::Ref<const Eigen::MatrixXd>& reference,
                   const std::vector<int>& channels, const std::vector<double>& weight, CycleFit* out,
                   std::string* message) {
  const auto fail = [&](const std::string& why) {
    if (message) *message = why;
    return Result::InvalidArgument;
  };
  const int bins = static_cast<int>(reference.rows());
  const int K = static_cast<int>(reference.cols());
  if (bins < 4) return fail("the reference cycle needs at least 4 bins, got " + std::to_string(bins));
  if (static_cast<int>(channels.size()) != K)
    return fail("the reference cycle has " + std::to_string(K) + " columns for " + std::to_string(channels.size()) +
                " channels");
  for (int c : channels)
    if (c < 0 || c >= pattern.channels())
      return fail("channel " + std::to_string(c) + " is not one of the pattern's " + std::to_string(pattern.channels()));
  if (!weight.empty() && static_cast<int>(weight.size()) != K)
    return fail("need one weight per channel (" + std::to_string(K) + "), got " + std::to_string(weight.size()));
  for (double w : weight)
    if (!std::isfinite(w) || w < 0.0) return fail("the weights must be finite and >= 0");
  if (!reference.allFinite()) return fail("the reference cycle holds non-finite values");
  CycleFit fit;
  fit.channel_error.assign(static_cast<size_t>(K), 0.0);
  // The judged channels, their variances and weights.
  std::vector<int> judged;
  std::vector<double> var, w;
  for (int k = 0; k < K; ++k) {
    const auto col = reference.col(k);
    const double v = (col.array() - col.mean()).square().mean();
    const double big = std::max(1.0, col.cwiseAbs().maxCoeff());
    const double wk = weight.empty() ? v : weight[static_cast<size_t>(k)];
    if (!(v > 1e-12 * big * big) || !(wk > 0.0)) continue;
    judged.push_back(k);
    var.push_back(v);
    w.push_back(wk);
  }
  const int J = static_cast<int>(judged.size());
  if (J == 0) {
    *out = fit;
    return Result::Ok;
  }
  // The grid of shifts from one evaluation of the cycle at n = kCycleShiftsPerBin bins phases:
  // bin i (phase (i + 0.5) / bins) shifted by m / n of a period is point S i + S / 2 + m of it.
  constexpr int S = kCycleShiftsPerBin;
  const int n = S * bins;
  Eigen::MatrixXd fine(n, J);
  for (int a = 0; a < J; ++a)
    for (int j = 0; j < n; ++j) fine(j, a) = pattern.evaluate(channels[static_cast<size_t>(judged[a])], kTwoPi * j / n);
  Eigen::VectorXd err2(J);
  const auto total_of = [&](const Eigen::VectorXd& e) {
    double total = 0.0;
    for (int a = 0; a < J; ++a) total += w[static_cast<size_t>(a)] * e[a] / var[static_cast<size_t>(a)];
    return total;
  };
  double best = 1e300;
  int best_m = 0;
  Eigen::VectorXd best_err2 = Eigen::VectorXd::Zero(J);
  for (int m = 0; m < n; ++m) {
    err2.setZero();
    for (int a = 0; a < J; ++a) {
      const auto ref = reference.col(judged[a]);
      for (int i = 0; i < bins; ++i) {
        const double d = fine((S * i + S / 2 + m) % n, a) - ref[i];
        err2[a] += d * d;
      }
    }
    const double total = total_of(err2);
    if (total < best) {
      best = total;
      best_m = m;
      best_err2 = err2;
    }
  }
  double best_shift = kTwoPi * best_m / n;
  // Refined between the neighbours of the best grid shift: a shift quantised to the grid alone
  // costs up to k pi / n of the k-th harmonic.
  const auto shifted = [&](double shift, Eigen::VectorXd* e) {
    e->setZero();
    for (int a = 0; a < J; ++a) {
      const int c = channels[static_cast<size_t>(judged[a])];
      const auto ref = reference.col(judged[a]);
      for (int i = 0; i < bins; ++i) {
        const double d = pattern.evaluate(c, kTwoPi * (i + 0.5) / bins + shift) - ref[i];
        (*e)[a] += d * d;
      }
    }
    return total_of(*e);
  };
  const double step = kTwoPi / n;
  const double shift = detail::golden_section_min([&](double s) { return shifted(s, &err2); },
                                                  best_shift - step, best_shift + step, 1e-9);
  if (shifted(shift, &err2) < best) {
    best_err2 = err2;
    best_shift = shift;
  }
  double sq = 0.0, weights = 0.0;
  for (int a = 0; a < J; ++a) {
    const double e2 = best_err2[a] / bins / var[static_cast<size_t>(a)];
    fit.channel_error[static_cast<size_t>(judged[a])] = std::sqrt(e2);
    sq += w[static_cast<size_t>(a)] * e2;
    weights += w[static_cast<size_t>(a)];
  }
  fit.error = std::sqrt(sq / weights);
  fit.shift = std::remainder(best_shift, kTwoPi);
  *out = fit;
  return Result::Ok;
}

LoopWindow splice_loop(const SignalView& s, const Normalization& norm, double period, double rate,
                       const SpliceOptions& t) {
  LoopWindow out;
  if (!ok(validate(s, nullptr)) || s.samples < 2 || !std::isfinite(period) || !(period > 0.0) || !std::isfinite(rate) ||
      !(rate > 0.0) || norm.mean.size() != s.channels || norm.scale.size() != s.channels)
    return out;
  const double grid_dt = std::min(period / 64.0, 1.0 / rate);
  const double Dc = s.duration();
  const int ng = static_cast<int>(std::ceil(Dc / grid_dt)) + 1;
  const Eigen::MatrixXd g = detail::resample(s, norm, 0.0, Dc, ng);
  const double h = Dc / ng;
  // Periods that fit with the whole range added; on a short recording, where one period is at
  // least short_share of it, the most whole periods that fit with the two grid points a seam is
  // judged over at least: a recording of 4.06 periods loops four of them (the count with the
  // range added, three, left a quarter of it unlearned while the waveform error and the Fourier
  // fit see all of it). On a long one a seam judged over two points only is not worth the one
  // period more.
  const int allowed = static_cast<int>(std::floor(Dc / (period * (1.0 + t.range))));
  const int most = static_cast<int>(std::floor((Dc - 2.0 * h) / period));
  const int periods = period >= t.short_share * Dc ? std::max(allowed, most) : allowed;
  const int quarter = std::max(2, static_cast<int>(std::lround(t.seam_periods * period / h)));
  int span = quarter;  // grid points the seam is judged over, for the window count at hand
  auto seam_of = [&](int si, int li) {
    double seam = 0.0;
    for (int q = 0; q < span; ++q) seam += (g.col(si + q) - g.col(si + li + q)).squaredNorm();
    return seam / span;
  };
  double best = 1e300;
  int best_si = -1, best_li = 0, best_span = quarter;
  out.start = 0.0;
  out.length = std::max(1, periods) * period;
  for (int n_p = std::max(2, periods); n_p >= std::max(2, periods - 1); --n_p) {
    span = std::clamp(ng - 1 - static_cast<int>(std::lround(n_p * period / h)), 2, quarter);
    // Prefer longer windows: they hold more of the demonstration (a loop of two of a
    // recording's three periods leaves a third of it unlearned). A seam is weighed by the
    // ratio of lengths to the power coverage_power.
    const double longer = std::pow(static_cast<double>(periods) / n_p, t.coverage_power);
    for (int li = static_cast<int>(std::floor(n_p * period * (1.0 - t.range) / h));
         li <= static_cast<int>(std::ceil(n_p * period * (1.0 + t.range) / h)); ++li) {
      // The seam decides the length only where it clearly prefers one: on a noisy recording
      // every length has about the same seam, and the window's edge, 3 % off, would win by
      // chance and set the period the oscillators learn (the loop's, not the signal's). A
      // length 1 % off n T costs twice its seam; on a clean signal the true length's seam is
      // near zero and wins regardless.
      const double off = (li * h / (n_p * period) - 1.0) / t.prior_scale;
      const double prior = 1.0 + off * off;
      for (int si = 0; si + li + span < ng; si += std::max(1, span / 4)) {
        const double seam = seam_of(si, li) * longer * prior;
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
    out.found = true;
    out.start = best_si * h;
    out.length = (best_li + offset) * h;
  }
  return out;
}

}  // namespace pcpg
