#include "tempo.hpp"

#include <algorithm>
#include <cmath>

#include "golden.hpp"
#include "pcpg/math.hpp"
#include "pcpg/metrics.hpp"

namespace pcpg::detail {
namespace {

/// The demonstration's phase over time, read by aligning a learned cycle with it.
struct PhaseTrack {
  std::vector<double> time, phase;  // window centres (s from the first sample) and phases (rad)
  double slope = 0.0;               // least-squares mean frequency (rad/s)
  double intercept = 0.0;           // phase of the fit at the first sample
  double deviation = 0.0;           // largest |phase - fit| (rad of the fundamental)
  double misfit = 1.0;              // RMS of the aligned cycle's misfit over the windows' deviation
  double jitter = 0.0;              // RMS second difference of the phase (rad): a drifting beat
                                    // bends the line smoothly; a cycle that does not fit jumps
  bool monotonic = false;
};

constexpr int kBins = 256;  // phase bins of a cycle table

/// One cycle in normalised units on kBins + 1 phases (the last repeats the first): (active, kBins + 1).
using CycleTable = Eigen::MatrixXd;

CycleTable pattern_cycle(const Pattern& pattern, const Normalization& norm, const std::vector<int>& active) {
  const int A = static_cast<int>(active.size());
  CycleTable table(A, kBins + 1);
  for (int a = 0; a < A; ++a) {
    const int c = active[static_cast<size_t>(a)];
    for (int b = 0; b <= kBins; ++b)
      table(a, b) = (pattern.evaluate(c, kTwoPi * b / kBins) - norm.mean[c]) / norm.scale[c];
  }
  return table;
}

/// The mean cycle of a signal whose phase at t (s from its first sample) is phase0 + w t:
/// every sample folded into its phase bin, and each bin the mean of the samples in it and its
/// two neighbours (0 where none of the three holds a sample).
CycleTable folded_cycle(const SignalView& s, const Normalization& norm, const std::vector<int>& active,
                        double phase0, double w) {
  const int A = static_cast<int>(active.size());
  const double D = s.duration();
  const int n = std::max(kBins * 4, static_cast<int>(std::ceil(D * w / kTwoPi)) * kBins / 4);
  const Eigen::MatrixXd g = resample(s, norm, 0.0, D, n);
  Eigen::MatrixXd sum = Eigen::MatrixXd::Zero(A, kBins);
  Eigen::VectorXd count = Eigen::VectorXd::Zero(kBins);
  for (int j = 0; j < n; ++j) {
    double u = (phase0 + w * D * j / n) / kTwoPi;
    const int b = std::min(kBins - 1, static_cast<int>((u - std::floor(u)) * kBins));
    for (int a = 0; a < A; ++a) sum(a, b) += g(active[static_cast<size_t>(a)], j);
    count[b] += 1.0;
  }
  CycleTable table(A, kBins + 1);
  for (int b = 0; b < kBins; ++b) {
    // three-bin average (the bins are 1.4 degrees of the cycle)
    double c = 0.0;
    Eigen::VectorXd v = Eigen::VectorXd::Zero(A);
    for (int d = -1; d <= 1; ++d) {
      const int bb = (b + d + kBins) % kBins;
      v += sum.col(bb);
      c += count[bb];
    }
    table.col(b) = c > 0.0 ? Eigen::VectorXd(v / c) : Eigen::VectorXd::Zero(A);
  }
  table.col(kBins) = table.col(0);
  return table;
}

/// Slides one cycle (normalised units, fundamental wf) along the demonstration half a period at
/// a time and finds, window by window, the phase at which the cycle fits best (one shared phase
/// for all channels, each weighted by its share of the motion), searching +-pi/2 around the
/// phase the previous window predicts (the whole circle for the first). A steady tempo gives a
/// straight line; a drifting one bends it.
PhaseTrack track_phase(const SignalView& s, const Normalization& norm, const std::vector<int>& active,
                       const Eigen::VectorXd& weight, const CycleTable& table, double wf) {
  PhaseTrack track;
  const double D = s.duration(), T = kTwoPi / wf;
  // 64 samples per period (fewer only for a recording of about two periods); not a compile-time
  // constant, which would have the optimiser unroll every inlined copy of the window loop.
  const int W = 2 * std::clamp(static_cast<int>(std::lround(32.0 * std::min(1.0, D / (2.0 * T)))), 16, 32);
  const int half = W / 2;
  constexpr int bins = kBins;
  const int n = static_cast<int>(std::floor(D / (T / W)));
  if (n < 2 * W) return track;
  const double h = D / n;
  const Eigen::MatrixXd g = resample(s, norm, 0.0, D, n);
  const int A = static_cast<int>(active.size());
  auto cost = [&](int centre, double phi) {
    double sum = 0.0;
    for (int m = -half; m < half; ++m) {
      double u = (phi + wf * m * h) / kTwoPi;
      u = (u - std::floor(u)) * bins;
      const int i0 = std::min(bins - 1, static_cast<int>(u));
      const double f = u - i0;
      for (int a = 0; a < A; ++a) {
        const double d = g(active[static_cast<size_t>(a)], centre + m) - (table(a, i0) + f * (table(a, i0 + 1) - table(a, i0)));
        sum += weight[active[static_cast<size_t>(a)]] * d * d;
      }
    }
    return sum;
  };
  double misfit = 0.0;
  int windows = 0;
  double prev = 0.0;
  for (int centre = half; centre + half <= n; centre += W / 2) {
    const bool first = track.time.empty();
    const double predicted = first ? 0.0 : prev + wf * (W / 2) * h;
    const int probes = first ? 64 : 17;
    double best_phi = predicted, best = 1e300;
    for (int i = 0; i < probes; ++i) {
      const double phi = first ? kTwoPi * i / probes : predicted - kPi / 2.0 + kPi * i / (probes - 1);
      const double c = cost(centre, phi);
      if (c < best) {
        best = c;
        best_phi = phi;
      }
    }
    prev = golden_section_min([&](double phi) { return cost(centre, phi); }, best_phi - kPi / 16.0,
                              best_phi + kPi / 16.0, 1e-4);
    best = std::min(best, cost(centre, prev));
    double var = 0.0;
    for (int a = 0; a < A; ++a) {
      const int c = active[static_cast<size_t>(a)];
      const Eigen::VectorXd v = g.row(c).segment(centre - half, W).transpose();
      var += weight[c] * (v.array() - v.mean()).square().sum();
    }
    misfit += var > 0.0 ? best / var : 1.0;
    ++windows;
    track.time.push_back(centre * h);
    track.phase.push_back(prev);
  }
  const int J = static_cast<int>(track.time.size());
  if (J < 3) return track;
  track.misfit = std::sqrt(misfit / windows);
  double st = 0.0, sp = 0.0, stt = 0.0, stp = 0.0;
  for (int j = 0; j < J; ++j) {
    st += track.time[static_cast<size_t>(j)];
    sp += track.phase[static_cast<size_t>(j)];
    stt += track.time[static_cast<size_t>(j)] * track.time[static_cast<size_t>(j)];
    stp += track.time[static_cast<size_t>(j)] * track.phase[static_cast<size_t>(j)];
  }
  track.slope = (J * stp - st * sp) / (J * stt - st * st);
  track.intercept = (sp - track.slope * st) / J;
  track.monotonic = track.slope > 0.0;
  for (int j = 0; j < J; ++j) {
    const double fit = track.intercept + track.slope * track.time[static_cast<size_t>(j)];
    track.deviation = std::max(track.deviation, std::abs(track.phase[static_cast<size_t>(j)] - fit));
    if (j > 0 && !(track.phase[static_cast<size_t>(j)] > track.phase[static_cast<size_t>(j - 1)])) track.monotonic = false;
  }
  double jitter = 0.0;
  for (int j = 1; j + 1 < J; ++j) {
    const double d2 = track.phase[static_cast<size_t>(j + 1)] - 2.0 * track.phase[static_cast<size_t>(j)] +
                      track.phase[static_cast<size_t>(j - 1)];
    jitter += d2 * d2;
  }
  track.jitter = std::sqrt(jitter / (J - 2));
  return track;
}

/// The demonstration resampled to a constant tempo: sample k of the copy is the demonstration
/// at the time its tracked phase reaches phase(0) + slope k dt (dt its mean step); the phase is
/// the track's, linear between window centres and continued at the mean slope beyond them.
/// times: the copy's sample times; values: samples x channels, raw units. Returns the phase at
/// the first sample (the copy's phase at t is that plus slope t).
double warp_to_constant_tempo(const SignalView& s, const PhaseTrack& track, std::vector<double>* times,
                              std::vector<double>* values) {
  const double D = s.duration();
  auto phase_at = [&](double u) {  // u: seconds from the first sample
    if (u <= track.time.front()) return track.phase.front() + track.slope * (u - track.time.front());
    if (u >= track.time.back()) return track.phase.back() + track.slope * (u - track.time.back());
    const auto it = std::upper_bound(track.time.begin(), track.time.end(), u);
    const int j = static_cast<int>(it - track.time.begin());
    const double f = (u - track.time[static_cast<size_t>(j - 1)]) / (track.time[static_cast<size_t>(j)] - track.time[static_cast<size_t>(j - 1)]);
    return track.phase[static_cast<size_t>(j - 1)] + f * (track.phase[static_cast<size_t>(j)] - track.phase[static_cast<size_t>(j - 1)]);
  };
  const double phase0 = phase_at(0.0), span = (phase_at(D) - phase0) / track.slope;
  const double dt = D / (s.samples - 1);
  const int samples = static_cast<int>(std::floor(span / dt + 1e-9)) + 1;
  times->resize(static_cast<size_t>(samples));
  values->resize(static_cast<size_t>(samples) * static_cast<size_t>(s.channels));
  // Invert the (increasing) phase by bisection on the original time.
  int hint = 0;
  for (int k = 0; k < samples; ++k) {
    const double target = phase0 + track.slope * k * dt;
    double lo = 0.0, hi = D;
    for (int it = 0; it < 60 && hi - lo > 1e-12 * D; ++it) {
      const double mid = 0.5 * (lo + hi);
      (phase_at(mid) < target ? lo : hi) = mid;
    }
    (*times)[static_cast<size_t>(k)] = s.times[0] + k * dt;
    interpolate(s, s.times[0] + std::min(D, 0.5 * (lo + hi)), &hint,
                values->data() + static_cast<size_t>(k) * static_cast<size_t>(s.channels));
  }
  return phase0;
}

}  // namespace

Eigen::MatrixXd resample(const SignalView& s, const Normalization& norm, double begin, double length, int n) {
  Eigen::MatrixXd out(s.channels, n);
  int hint = 0;
  for (int j = 0; j < n; ++j) {
    interpolate(s, s.times[0] + begin + length * j / n, &hint, out.col(j).data());
    out.col(j) = (out.col(j) - norm.mean).cwiseQuotient(norm.scale);
  }
  return out;
}

double periodicity(const SignalView& s, const Normalization& norm, const std::vector<int>& active,
                   const Eigen::VectorXd& weight, double w) {
  const double D = s.duration();
  const int n = std::clamp(static_cast<int>(D * std::max(20.0, 8.0 * w / kTwoPi)), 64, 40000);
  const Eigen::MatrixXd grid = resample(s, norm, 0.0, D, n);
  const int lag = static_cast<int>(std::lround(kTwoPi / w / (D / n)));
  if (lag < 1 || lag >= n) return 0.0;
  // The mean of repeat_error (pcpg/metrics.hpp) over the whole grid: the loader's measure of
  // where a recording is rhythmic, taken over all of it.
  const int C = static_cast<int>(grid.rows());
  std::vector<double> wc(static_cast<size_t>(C), 0.0), var(static_cast<size_t>(C), 0.0);
  for (int c : active) {
    wc[static_cast<size_t>(c)] = weight[c];
    var[static_cast<size_t>(c)] = (grid.row(c).array() - grid.row(c).mean()).square().sum() / n;
  }
  const std::vector<double> e = repeat_error(grid.data(), n, C, lag, wc.data(), var.data());  // grid: C x n, sample-major
  if (e.empty()) return 0.0;
  double sum = 0.0;
  for (double v : e) sum += v;
  return 1.0 - sum / static_cast<double>(e.size());
}

bool propose_constant_tempo(const SignalView& s, const Normalization& norm, const std::vector<int>& active,
                            const Eigen::VectorXd& weight, const Pattern& pattern, double wf,
                            double current_periodicity, bool warped, double* deviation, std::vector<double>* times,
                            std::vector<double>* values, double* phase0, double* slope, bool* original) {
  PhaseTrack track = track_phase(s, norm, active, weight, pattern_cycle(pattern, norm, active), wf);
  *deviation = track.deviation;
  *original = false;
  if (warped && track.monotonic && track.deviation <= kSteadyBeat) {
    // The demonstration keeps a steady beat after all (an earlier round's cycle was wrong).
    *original = true;
    *phase0 = track.intercept;
    *slope = track.slope;
    return true;
  }
  // A drifting beat bends the tracked line further than a cycle that does not fit makes it jump.
  if (!track.monotonic || track.misfit >= 1.0 || track.deviation <= std::max(kSteadyBeat, 3.0 * track.jitter)) return false;
  *phase0 = warp_to_constant_tempo(s, track, times, values);
  *slope = track.slope;
  // The round's cycle may be poor (a fundamental still wrong, harmonics missing): refine the
  // cycle as the mean cycle of the copy, track the demonstration again with it, twice.
  for (int pass = 0; pass < 2 && times->size() >= 4; ++pass) {
    const SignalView copy{times->data(), values->data(), static_cast<int>(times->size()), s.channels};
    PhaseTrack again = track_phase(s, norm, active, weight, folded_cycle(copy, norm, active, *phase0, *slope), *slope);
    if (!again.monotonic || again.misfit >= track.misfit) break;
    track = std::move(again);
    *phase0 = warp_to_constant_tempo(s, track, times, values);
    *slope = track.slope;
  }
  if (times->size() < 4) return false;
  const SignalView copy{times->data(), values->data(), static_cast<int>(times->size()), s.channels};
  if (copy.duration() < 2.0 * kTwoPi / track.slope) return false;
  // A copy worth learning repeats itself clearly (a poor track makes a poor copy: better than
  // the recording, yet far from periodic) and better than the signal the round learned.
  const double p = periodicity(copy, norm, active, weight, track.slope);
  return p >= 0.5 && p - current_periodicity > (warped ? 0.02 : 0.05);
}

}  // namespace pcpg::detail
