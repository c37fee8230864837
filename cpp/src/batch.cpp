#include "pcpg/batch.hpp"

#include "batch_loop.hpp"

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <sstream>
#include <vector>

namespace pcpg {

using detail::say;

namespace {

/// Slope at sample k of channel c from its neighbours (one-sided at the ends): Catmull-Rom.
double finite_difference_slope(const SignalView& s, int k, int c) {
  const int lo = std::max(0, k - 1), hi = std::min(s.samples - 1, k + 1);
  return (s.value(hi, c) - s.value(lo, c)) / (s.times[hi] - s.times[lo]);
}

}  // namespace

void interpolate(const SignalView& s, double t, int* hint, double* out) noexcept {
  const int last = s.samples - 1;
  int k = (*hint >= 0 && *hint < last) ? *hint : 0;
  if (t < s.times[k]) {
    // Backwards (the loop wrapped): binary search from the start.
    int lo = 0, hi = k;
    while (hi - lo > 1) {
      const int mid = (lo + hi) / 2;
      (s.times[mid] <= t ? lo : hi) = mid;
    }
    k = lo;
  }
  while (k + 1 < last && s.times[k + 1] <= t) ++k;
  *hint = k;
  const double t0 = s.times[k], t1 = s.times[k + 1], h = t1 - t0;
  double a = (t - t0) / h;
  a = a < 0.0 ? 0.0 : (a > 1.0 ? 1.0 : a);
  const double a2 = a * a, a3 = a2 * a;
  const double h00 = 2 * a3 - 3 * a2 + 1, h10 = a3 - 2 * a2 + a, h01 = -2 * a3 + 3 * a2, h11 = a3 - a2;
  if (s.slopes) {
    const double* m0 = s.slopes + static_cast<std::ptrdiff_t>(k) * s.channels;
    const double* m1 = m0 + s.channels;
    for (int c = 0; c < s.channels; ++c)
      out[c] = h00 * s.value(k, c) + h10 * h * m0[c] + h01 * s.value(k + 1, c) + h11 * h * m1[c];
    return;
  }
  for (int c = 0; c < s.channels; ++c)
    out[c] = h00 * s.value(k, c) + h10 * h * finite_difference_slope(s, k, c) + h01 * s.value(k + 1, c) +
             h11 * h * finite_difference_slope(s, k + 1, c);
}

void spline_slopes(const SignalView& s, double* m) {
  const int n = s.samples, C = s.channels;
  if (n < 2 || C < 1) return;
  auto at = [&](int k, int c) -> double& { return m[static_cast<std::ptrdiff_t>(k) * C + c]; };
  auto h = [&](int k) { return s.times[k + 1] - s.times[k]; };
  auto delta = [&](int k, int c) { return (s.value(k + 1, c) - s.value(k, c)) / h(k); };
  if (n < 4) {  // too few knots for not-a-knot ends: the finite differences of interpolate()
    for (int k = 0; k < n; ++k)
      for (int c = 0; c < C; ++c) at(k, c) = finite_difference_slope(s, k, c);
    return;
  }
  // Tridiagonal system in the slopes (lower a, diagonal b, upper u, right-hand side in m):
  // continuity of the second derivative at every interior knot, and a continuous third
  // derivative at the second and the second-last knot (not-a-knot). Thomas algorithm, with
  // the forward sweep's coefficients shared by all channels.
  std::vector<double> upper(static_cast<size_t>(n));
  double d = h(0) + h(1);
  double b = h(1), u = d;
  for (int c = 0; c < C; ++c) at(0, c) = ((h(0) + 2.0 * d) * h(1) * delta(0, c) + h(0) * h(0) * delta(1, c)) / d;
  upper[0] = u / b;
  for (int c = 0; c < C; ++c) at(0, c) /= b;
  for (int k = 1; k < n; ++k) {
    double a;
    if (k < n - 1) {
      a = h(k);
      b = 2.0 * (h(k - 1) + h(k));
      u = h(k - 1);
    } else {
      d = h(n - 3) + h(n - 2);
      a = d;
      b = h(n - 3);
      u = 0.0;
    }
    const double pivot = b - a * upper[static_cast<size_t>(k - 1)];
    upper[static_cast<size_t>(k)] = u / pivot;
    for (int c = 0; c < C; ++c) {
      const double rhs = k < n - 1 ? 3.0 * (h(k) * delta(k - 1, c) + h(k - 1) * delta(k, c))
                                   : (h(n - 2) * h(n - 2) * delta(n - 3, c) + (2.0 * d + h(n - 2)) * h(n - 3) * delta(n - 2, c)) / d;
      at(k, c) = (rhs - a * at(k - 1, c)) / pivot;
    }
  }
  for (int k = n - 2; k >= 0; --k)
    for (int c = 0; c < C; ++c) at(k, c) -= upper[static_cast<size_t>(k)] * at(k + 1, c);
}

Result validate(const SignalView& s, std::string* message) {
  if (!s.times || !s.values || s.samples < 2 || s.channels < 1) {
    say(message, "the signal needs at least 2 samples and 1 channel");
    return Result::SizeMismatch;
  }
  for (int k = 0; k < s.samples; ++k) {
    if (!std::isfinite(s.times[k])) {
      say(message, "time " + std::to_string(k) + " is not finite");
      return Result::NonFiniteInput;
    }
    if (k > 0 && !(s.times[k] > s.times[k - 1])) {
      say(message, "times must increase strictly (sample " + std::to_string(k) + ")");
      return Result::InvalidArgument;
    }
    for (int c = 0; c < s.channels; ++c)
      if (!std::isfinite(s.value(k, c))) {
        say(message, "value at sample " + std::to_string(k) + ", channel " + std::to_string(c) +
                         " is not finite");
        return Result::NonFiniteInput;
      }
  }
  return Result::Ok;
}

Normalization compute_normalization(const SignalView& s) {
  Normalization n;
  n.mean.setZero(s.channels);
  n.scale.setOnes(s.channels);
  n.constant.setConstant(s.channels, false);
  if (s.samples < 1) return n;
  for (int c = 0; c < s.channels; ++c) {
    // Trapezoidal time averages, so irregular sampling does not bias the statistics.
    double sum = 0.0, sum2 = 0.0, total = 0.0;
    double lo = s.value(0, c), hi = lo;
    for (int k = 0; k + 1 < s.samples; ++k) {
      const double h = s.times[k + 1] - s.times[k];
      const double v0 = s.value(k, c), v1 = s.value(k + 1, c);
      sum += 0.5 * h * (v0 + v1);
      sum2 += 0.5 * h * (v0 * v0 + v1 * v1);
      total += h;
      lo = std::min(lo, v1);
      hi = std::max(hi, v1);
    }
    if (total <= 0.0) continue;
    const double mean = sum / total;
    const double var = std::max(0.0, sum2 / total - mean * mean);
    n.mean[c] = mean;
    const double spread = hi - lo;
    const double tiny = 1e-9 * std::max(1.0, std::abs(mean));
    if (spread <= tiny || std::sqrt(var) <= tiny) {
      n.constant[c] = true;
      n.scale[c] = 1.0;
    } else {
      n.scale[c] = std::sqrt(2.0 * var);
    }
  }
  return n;
}

Result integrate(Learner& learner, const SignalView& signal, const BatchOptions& o, History* history,
                 const ProgressFunction& progress, std::string* message, const SampleFunction& sample) {
  const int n = learner.oscillators(), channels = learner.channels();
  History scratch;
  History* h = history ? history : &scratch;
  long planned = 0, made = 0;
  bool sized = false;
  auto record = [&](long row) {
    if (!history) return;
    if (!sized) {
      detail::size_history(h, planned, n, channels);
      sized = true;
    }
    h->time[row] = learner.time();
    for (int i = 0; i < n; ++i) {
      const double scale = learner.normalization_scale()[learner.channel_of(i)];
      h->frequency(row, i) = learner.frequency()[i];
      h->amplitude(row, i) = learner.amplitude()[i] * scale;
      h->phase(row, i) = learner.phase_offset()[i];
    }
    for (int c = 0; c < channels; ++c)
      h->offset(row, c) = learner.normalization_mean()[c] + learner.normalization_scale()[c] * learner.offset()[c];
  };
  auto explain = [&](Result r) -> std::string {
    if (r != Result::InvalidArgument) return {};
    std::ostringstream os;
    os << " (a frequency of " << learner.frequency().cwiseAbs().maxCoeff() << " rad/s is too high for dt = " << o.dt
       << " s)";
    return os.str();
  };
  const Result r = detail::drive_loop(
      signal, channels, learner.options().integrator == Integrator::RK4, o, "learner",
      [&](const double* b, const double* m, const double* e, double dt) { return learner.step(b, m, e, dt); }, record,
      explain, progress, message, &made, &planned, sample);
  if (history) {
    if (!sized) detail::size_history(h, 0, n, channels);
    detail::trim_history(h, made);
  }
  return r;
}

}  // namespace pcpg
