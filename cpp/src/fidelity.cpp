#include "pcpg/fidelity.hpp"

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <limits>

#include "golden.hpp"

namespace pcpg {
namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
constexpr double kInf = std::numeric_limits<double>::infinity();
constexpr int kSub = 4;  // grid points per candidate step

/// The recording on the grid and the pattern's cycle, and the cost of a cycle between two times.
struct Aligner {
  Eigen::MatrixXd grid;     // (C, n): column q at start + q h
  Eigen::MatrixXd cycle;    // pattern's cycle (bins, C)
  Eigen::MatrixXd phases;   // the same, transposed (C, bins): a bin's channels side by side
  std::vector<int> judged;  // channels compared
  double start = 0.0, h = 0.0;
  int bins = 0;

  /// Sum over the judged channels and the bins of (recording - pattern)^2 for a cycle over [a, b].
  double cost(double a, double b) const {
    const double last = static_cast<double>(grid.cols() - 1);
    double sum = 0.0;
    for (int i = 0; i < bins; ++i) {
      double f = (a + (i + 0.5) / bins * (b - a) - start) / h;
      f = std::clamp(f, 0.0, last);
      const int q = std::min(static_cast<int>(f), static_cast<int>(last) - 1);
      const double r = f - q;
      const double* p = phases.col(i).data();
      for (int c : judged) {
        const double x = grid(c, q) + r * (grid(c, q + 1) - grid(c, q));
        const double d = x - p[c];
        sum += d * d;
      }
    }
    return sum;
  }
};

/// One path of the dynamic programme: the candidate indices of its boundaries.
struct Path {
  std::vector<int> nodes;
  double total = 0.0;  // sum of the cycles' costs
  double mean() const { return nodes.size() > 1 ? total / static_cast<double>(nodes.size() - 1) : kInf; }
};

/// The path of cycles (lengths lmin..lmax steps) from a start node (index < start_end) to an end
/// node (index > M - end_span) minimising sum(cost - lambda); cost(j, l) at table[j * nl + l - lmin].
Path best_path(const std::vector<double>& table, int M, int lmin, int lmax, int start_end, int end_from, double lambda) {
  const int nl = lmax - lmin + 1;
  std::vector<double> with(static_cast<size_t>(M + 1), kInf);  // best value with >= 1 cycle
  std::vector<int> from(static_cast<size_t>(M + 1), -1);
  const auto open = [&](int j) {  // best value of a path that may continue from j (>= 0 cycles)
    return std::min(j < start_end ? 0.0 : kInf, with[static_cast<size_t>(j)]);
  };
  for (int j = 0; j <= M; ++j) {
    const double v = open(j);
    if (!std::isfinite(v)) continue;
    for (int l = lmin; l <= lmax && j + l <= M; ++l) {
      const double c = table[static_cast<size_t>(j) * static_cast<size_t>(nl) + static_cast<size_t>(l - lmin)];
      const double total = v + c - lambda;
      if (total < with[static_cast<size_t>(j + l)]) {
        with[static_cast<size_t>(j + l)] = total;
        from[static_cast<size_t>(j + l)] = j;
      }
    }
  }
  Path p;
  int end = -1;
  double best = kInf;
  for (int j = std::max(0, end_from); j <= M; ++j)
    if (with[static_cast<size_t>(j)] < best) {
      best = with[static_cast<size_t>(j)];
      end = j;
    }
  if (end < 0) return p;
  // Back from the end: a node continues backwards while its best value came through a cycle
  // (it may also be a start: it is one when the start's 0 is at least as good).
  std::vector<int> back{end};
  int j = end;
  for (;;) {
    const int i = from[static_cast<size_t>(j)];
    const int l = j - i;
    p.total += table[static_cast<size_t>(i) * static_cast<size_t>(nl) + static_cast<size_t>(l - lmin)];
    back.push_back(i);
    j = i;
    if (j < start_end && 0.0 <= with[static_cast<size_t>(j)]) break;
    if (from[static_cast<size_t>(j)] < 0) break;
  }
  p.nodes.assign(back.rbegin(), back.rend());
  return p;
}

/// Boundaries minimising the mean cost per cycle: Dinkelbach's iteration of best_path.
Path mean_best_path(const std::vector<double>& table, int M, int lmin, int lmax, int start_end, int end_from) {
  Path best = best_path(table, M, lmin, lmax, start_end, end_from, 0.0);
  for (int it = 0; it < 30 && !best.nodes.empty(); ++it) {
    const double lambda = best.mean();
    const Path next = best_path(table, M, lmin, lmax, start_end, end_from, lambda);
    if (next.nodes.empty() || !(next.mean() < lambda * (1.0 - 1e-12))) break;
    best = next;
  }
  return best;
}

/// Lag (rad in (-pi, pi]) by which column p lags column m: the circular shift s maximising
/// sum_i (p[i + s] - mean p)(m[i] - mean m), refined by a parabola.
double lag_of(const Eigen::VectorXd& p, const Eigen::VectorXd& m) {
  const int n = static_cast<int>(p.size());
  const Eigen::VectorXd pc = p.array() - p.mean(), mc = m.array() - m.mean();
  std::vector<double> r(static_cast<size_t>(n), 0.0);
  for (int s = 0; s < n; ++s) {
    double sum = 0.0;
    for (int i = 0; i < n; ++i) sum += pc[(i + s) % n] * mc[i];
    r[static_cast<size_t>(s)] = sum;
  }
  const int s = static_cast<int>(std::max_element(r.begin(), r.end()) - r.begin());
  const double y0 = r[static_cast<size_t>((s + n - 1) % n)], y1 = r[static_cast<size_t>(s)],
               y2 = r[static_cast<size_t>((s + 1) % n)];
  const double den = y0 - 2.0 * y1 + y2;
  const double off = den < 0.0 ? std::clamp(0.5 * (y0 - y2) / den, -0.5, 0.5) : 0.0;
  return wrap_pi(kTwoPi * (s + off) / n);
}

}  // namespace

Result cycle_fidelity(const Pattern& pattern, const SignalView& s, const FidelityOptions& o, CycleFidelity* out,
                      std::string* message) {
  const auto fail = [&](Result r, const std::string& why) {
    if (message) *message = why;
    return r;
  };
  std::string problem;
  const Result valid = validate(s, &problem);
  if (!ok(valid)) return fail(valid, problem);
  if (s.channels != pattern.channels())
    return fail(Result::SizeMismatch, "the pattern has " + std::to_string(pattern.channels()) +
                                          " channels, the recording " + std::to_string(s.channels));
  if (o.bins < 4 || o.steps_per_period < 8 || !(o.min_cycle > 0.0 && o.min_cycle <= 1.0) || !(o.max_cycle >= 1.0) ||
      !std::isfinite(o.max_cycle) || o.max_cycles < 1 || !(o.variation_floor >= 0.0) || !(o.still_amplitude >= 0.0) ||
      !std::isfinite(o.min_periodicity) || !(o.lost_ratio >= 0.0) || !(o.overshoot_ratio >= o.lost_ratio) ||
      !(o.invented_factor >= 0.0) || !(o.max_ratio > 0.0) || o.ratio_cycles < 0)
    return fail(Result::InvalidArgument,
                "fidelity options: need bins >= 4, steps_per_period >= 8, 0 < min_cycle <= 1 <= max_cycle, "
                "max_cycles >= 1, variation_floor, still_amplitude, lost_ratio, invented_factor >= 0, "
                "overshoot_ratio >= lost_ratio, max_ratio > 0, ratio_cycles >= 0");
  const double T = pattern.period();
  const double t_first = s.times[0], t_last = s.times[s.samples - 1];
  const double D = t_last - t_first;
  if (!(D >= T * (1.0 - 1e-9)))
    return fail(Result::TooShort, "the recording (" + std::to_string(D) + " s) is shorter than one period of the pattern (" +
                                      std::to_string(T) + " s)");
  const int C = s.channels, bins = o.bins, S = o.steps_per_period;

  // The window: the last max_cycles periods at most, on candidate steps g and a grid of g / kSub.
  const double g = T / S;
  const double window = std::min(D, o.max_cycles * T);
  const double ws = t_last - window;
  const int M = std::max(S, static_cast<int>(std::floor(window / g + 1e-9)));
  const int n = kSub * M + 1;
  const double h = g / kSub;
  // The samples that cover the window (one before it), with their spline's slopes.
  int first = static_cast<int>(std::upper_bound(s.times, s.times + s.samples, ws) - s.times) - 1;
  first = std::clamp(first, 0, s.samples - 2);
  SignalView part{s.times + first, s.values + static_cast<std::ptrdiff_t>(first) * C, s.samples - first, C, nullptr};
  std::vector<double> slopes;
  if (s.slopes) {
    part.slopes = s.slopes + static_cast<std::ptrdiff_t>(first) * C;
  } else {
    slopes.resize(static_cast<size_t>(part.samples) * static_cast<size_t>(C));
    spline_slopes(part, slopes.data());
    part.slopes = slopes.data();
  }
  Aligner al;
  al.bins = bins;
  al.start = ws;
  al.h = h;
  al.grid.resize(C, n);
  {
    int hint = 0;
    std::vector<double> v(static_cast<size_t>(C));
    for (int q = 0; q < n; ++q) {
      interpolate(part, std::min(ws + q * h, t_last), &hint, v.data());
      for (int c = 0; c < C; ++c) al.grid(c, q) = v[static_cast<size_t>(c)];
    }
  }
  // The judged channels: the ones that move over the window.
  Eigen::VectorXd level(C), var(C);
  for (int c = 0; c < C; ++c) {
    level[c] = al.grid.row(c).mean();
    var[c] = (al.grid.row(c).array() - level[c]).square().mean();
    const double big = std::max(1.0, al.grid.row(c).cwiseAbs().maxCoeff());
    if (var[c] > 1e-12 * big * big) al.judged.push_back(c);
  }
  if (al.judged.empty()) return fail(Result::NoRhythm, "every channel of the recording is constant: nothing moves to compare");
  al.cycle.resize(bins, C);
  for (int c = 0; c < C; ++c)
    for (int i = 0; i < bins; ++i) al.cycle(i, c) = pattern.evaluate(c, kTwoPi * (i + 0.5) / bins);
  al.phases = al.cycle.transpose();

  // Every candidate cycle's cost: cycle (j, l) covers grid points kSub j .. kSub (j + l); the
  // fractional offsets of its bins depend on l alone.
  const int lmin = std::max(1, static_cast<int>(std::ceil(o.min_cycle * S - 1e-9)));
  const int lmax = std::max(lmin, static_cast<int>(std::floor(o.max_cycle * S + 1e-9)));
  const int nl = lmax - lmin + 1;
  std::vector<double> table(static_cast<size_t>(M + 1) * static_cast<size_t>(nl), kInf);
  {
    std::vector<int> base(static_cast<size_t>(bins));
    std::vector<double> frac(static_cast<size_t>(bins));
    for (int l = lmin; l <= lmax; ++l) {
      for (int i = 0; i < bins; ++i) {
        const double f = (i + 0.5) / bins * kSub * l;
        base[static_cast<size_t>(i)] = static_cast<int>(f);
        frac[static_cast<size_t>(i)] = f - std::floor(f);
      }
      for (int j = 0; j + l <= M; ++j) {
        double sum = 0.0;
        for (int i = 0; i < bins; ++i) {
          const int q = kSub * j + base[static_cast<size_t>(i)];
          const double r = frac[static_cast<size_t>(i)];
          const double* x0 = al.grid.col(q).data();
          const double* x1 = al.grid.col(q + 1).data();
          const double* p = al.phases.col(i).data();
          for (int c : al.judged) {
            const double d = x0[c] + r * (x1[c] - x0[c]) - p[c];
            sum += d * d;
          }
        }
        table[static_cast<size_t>(j) * static_cast<size_t>(nl) + static_cast<size_t>(l - lmin)] = sum;
      }
    }
  }
  // First pass: the ends anywhere within the longest cycle of the window's ends; second: within
  // the person's mean period from the first pass (so that no whole cycle is left out at an end).
  const auto span_steps = [&](double seconds) { return std::clamp(static_cast<int>(std::ceil(seconds / g - 1e-9)), 1, M + 1); };
  Path path = mean_best_path(table, M, lmin, lmax, span_steps(o.max_cycle * T), M - span_steps(o.max_cycle * T) + 1);
  if (path.nodes.empty()) return fail(Result::TooShort, "no cycle of the allowed lengths fits in the recording");
  {
    const double mean_period = (path.nodes.back() - path.nodes.front()) * g / static_cast<double>(path.nodes.size() - 1);
    const int span = span_steps(std::clamp(mean_period, o.min_cycle * T, o.max_cycle * T));
    Path second = mean_best_path(table, M, lmin, lmax, span, M - span + 1);
    if (!second.nodes.empty()) path = second;
  }
  const int N = static_cast<int>(path.nodes.size()) - 1;
  std::vector<double> b(static_cast<size_t>(N + 1));
  for (int k = 0; k <= N; ++k) b[static_cast<size_t>(k)] = ws + path.nodes[static_cast<size_t>(k)] * g;

  // Off the grid: a common shift, then each boundary in turn.
  const double wend = ws + M * g;
  const double shortest = o.min_cycle * T, longest = o.max_cycle * T, tol = 1e-3 * g;
  const auto total_cost = [&](double shift) {
    double sum = 0.0;
    for (int k = 0; k < N; ++k) sum += al.cost(b[static_cast<size_t>(k)] + shift, b[static_cast<size_t>(k + 1)] + shift);
    return sum;
  };
  {
    const double lo = std::max(-g, ws - b.front()), hi = std::min(g, wend - b.back());
    if (hi > lo) {
      const double shift = detail::golden_section_min(total_cost, lo, hi, tol);
      if (total_cost(shift) < total_cost(0.0))
        for (double& x : b) x += shift;
    }
  }
  for (int sweep = 0; sweep < 3; ++sweep)
    for (int k = 0; k <= N; ++k) {
      const size_t K = static_cast<size_t>(k);
      double lo = b[K] - g, hi = b[K] + g;
      if (k > 0) lo = std::max(lo, b[K - 1] + shortest), hi = std::min(hi, b[K - 1] + longest);
      if (k < N) lo = std::max(lo, b[K + 1] - longest), hi = std::min(hi, b[K + 1] - shortest);
      if (k == 0) lo = std::max(lo, ws);
      if (k == N) hi = std::min(hi, wend);
      if (!(hi > lo)) continue;
      const auto around = [&](double x) {
        return (k > 0 ? al.cost(b[K - 1], x) : 0.0) + (k < N ? al.cost(x, b[K + 1]) : 0.0);
      };
      const double x = detail::golden_section_min(around, lo, hi, tol);
      if (around(x) < around(b[K])) b[K] = x;
    }

  // The cycles, read from the recording's spline.
  std::vector<Eigen::MatrixXd> X(static_cast<size_t>(N), Eigen::MatrixXd(bins, C));
  {
    int hint = 0;
    std::vector<double> v(static_cast<size_t>(C));
    for (int k = 0; k < N; ++k)
      for (int i = 0; i < bins; ++i) {
        const double t = b[static_cast<size_t>(k)] + (i + 0.5) / bins * (b[static_cast<size_t>(k + 1)] - b[static_cast<size_t>(k)]);
        interpolate(part, t, &hint, v.data());
        for (int c = 0; c < C; ++c) X[static_cast<size_t>(k)](i, c) = v[static_cast<size_t>(c)];
      }
  }
  CycleFidelity f;
  f.cycles = N;
  f.boundaries = b;
  f.period = (b.back() - b.front()) / N;
  f.pattern_cycle = al.cycle;
  f.person_cycle = Eigen::MatrixXd::Zero(bins, C);
  for (const auto& x : X) f.person_cycle += x;
  f.person_cycle /= N;
  {
    double r_mean = 0.0;
    std::vector<double> r(static_cast<size_t>(N + 1));
    for (int k = 0; k <= N; ++k) r_mean += (r[static_cast<size_t>(k)] = b[static_cast<size_t>(k)] - b.front() - k * f.period);
    r_mean /= N + 1;
    for (double x : r) f.drift = std::max(f.drift, kTwoPi * std::abs(x - r_mean) / f.period);
  }
  const size_t Cs = static_cast<size_t>(C);
  f.channel_error.assign(Cs, kNaN);
  f.channel_variation.assign(Cs, kNaN);
  f.channel_rms.assign(Cs, 0.0);
  f.person_amplitude.assign(Cs, 0.0);
  f.pattern_amplitude.assign(Cs, 0.0);
  f.amplitude_ratio.assign(Cs, kNaN);
  f.phase_lag.assign(Cs, kNaN);
  f.periodicity.assign(Cs, 0.0);
  double err_sum = 0.0, var_sum = 0.0, spread_sum = 0.0;
  std::vector<double> per_cycle(static_cast<size_t>(N), 0.0);
  std::vector<bool> judged(Cs, false);
  for (int c : al.judged) judged[static_cast<size_t>(c)] = true;
  for (int c = 0; c < C; ++c) {
    const size_t cs = static_cast<size_t>(c);
    double mean = 0.0;
    for (const auto& x : X) mean += x.col(c).sum();
    mean /= static_cast<double>(N) * bins;
    double sigma2 = 0.0, err2 = 0.0, spread2 = 0.0;
    for (int k = 0; k < N; ++k) {
      const auto col = X[static_cast<size_t>(k)].col(c);
      sigma2 += (col.array() - mean).square().sum();
      const double e = (col - al.cycle.col(c)).squaredNorm();
      err2 += e;
      if (judged[cs]) per_cycle[static_cast<size_t>(k)] += e;
      spread2 += (col - f.person_cycle.col(c)).squaredNorm();
    }
    sigma2 /= static_cast<double>(N) * bins;
    err2 /= static_cast<double>(N) * bins;
    spread2 = N > 1 ? spread2 / (static_cast<double>(N - 1) * bins) : kNaN;
    f.channel_rms[cs] = std::sqrt(err2);
    // The amplitude of the person's mean aligned cycle: the cycles are aligned one by one, so a
    // drifting tempo does not shrink it, and the recording's noise averages out (a single cycle's
    // peak-to-peak holds the noise's extremes: 8.9 deg against 6.8 deg for a Kinect elbow yaw).
    f.person_amplitude[cs] = f.person_cycle.col(c).maxCoeff() - f.person_cycle.col(c).minCoeff();
    f.pattern_amplitude[cs] = al.cycle.col(c).maxCoeff() - al.cycle.col(c).minCoeff();
    if (judged[cs] && sigma2 > 0.0) {
      f.channel_error[cs] = std::sqrt(err2 / sigma2);
      f.channel_variation[cs] = std::sqrt(spread2 / sigma2);
      err_sum += err2;
      var_sum += sigma2;
      spread_sum += spread2;
    }
    const bool still = f.person_amplitude[cs] < o.still_amplitude;
    if (!still) {
      f.amplitude_ratio[cs] = f.pattern_amplitude[cs] / f.person_amplitude[cs];
      const double pv = (al.cycle.col(c).array() - al.cycle.col(c).mean()).square().mean();
      const double big = std::max(1.0, al.cycle.col(c).cwiseAbs().maxCoeff());
      if (pv > 1e-12 * big * big) f.phase_lag[cs] = lag_of(al.cycle.col(c), f.person_cycle.col(c));
    }
    // The autocorrelation one mean period later, over the window's grid (0 for a constant joint).
    if (judged[cs]) {
      const double lag = f.period / h;
      const int L = static_cast<int>(std::floor(lag));
      if (L + 2 <= n - 1) {
        const auto at = [&](int LL) {
          double sum = 0.0;
          for (int q = 0; q + LL < n; ++q) sum += (al.grid(c, q) - level[c]) * (al.grid(c, q + LL) - level[c]);
          return sum / (n - LL) / var[c];
        };
        const double r0 = at(L), r1 = at(L + 1);
        f.periodicity[cs] = std::clamp(r0 + (lag - L) * (r1 - r0), -1.0, 1.0);
      } else {
        f.periodicity[cs] = kNaN;
      }
    }
  }
  f.error = var_sum > 0.0 ? std::sqrt(err_sum / var_sum) : 0.0;
  for (int k = 0; k < N; ++k)
    f.cycle_errors.push_back(var_sum > 0.0 ? std::sqrt(per_cycle[static_cast<size_t>(k)] / bins / var_sum) : 0.0);
  if (N > 1 && var_sum > 0.0) {
    f.variation = std::sqrt(spread_sum / var_sum);
    f.ratio = f.error / std::max(f.variation, o.variation_floor);
    if (!std::isfinite(f.ratio)) f.ratio = kNaN;  // 0 / 0 with a zero floor
  }
  for (int c = 0; c < C; ++c) {
    const size_t cs = static_cast<size_t>(c);
    const bool still = f.person_amplitude[cs] < o.still_amplitude;
    if (!still && f.periodicity[cs] >= o.min_periodicity) {
      f.carriers.push_back(c);
      if (f.amplitude_ratio[cs] < o.lost_ratio) f.lost.push_back(c);
      if (f.amplitude_ratio[cs] > o.overshoot_ratio) f.overshoot.push_back(c);
    }
    if (still && f.pattern_amplitude[cs] >= o.still_amplitude &&
        f.pattern_amplitude[cs] > o.invented_factor * f.person_amplitude[cs])
      f.invented.push_back(c);
  }
  f.faithful = f.lost.empty() && f.overshoot.empty() && f.invented.empty() &&
               (N < o.ratio_cycles || f.ratio <= o.max_ratio);
  *out = std::move(f);
  return Result::Ok;
}

}  // namespace pcpg
