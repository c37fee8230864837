#include "pcpg/learner.hpp"

#include <algorithm>
#include <cmath>
#include <complex>
#include <map>
#include <stdexcept>
#include <string>

#include "pcpg/math.hpp"
#include "fast_math.hpp"

namespace pcpg {
namespace {
constexpr double kMinRadius = 1e-9;     // guard of 1/r near the origin
constexpr double kMinFrequency = 1e-9;  // guard of 1/w_0 (rad/s)
}  // namespace

void Learner::Stage::resize(int n, int channels) {
  for (Eigen::VectorXd* v : {&x, &y, &w, &a, &p}) v->setZero(n);
  c.setZero(channels);
}

void Learner::Stage::swap(Stage& o) noexcept {
  x.swap(o.x); y.swap(o.y); w.swap(o.w); a.swap(o.a); p.swap(o.p); c.swap(o.c);
}

void Learner::Stage::assign(const Stage& o) noexcept {
  x = o.x; y = o.y; w = o.w; a = o.a; p = o.p; c = o.c;
}

void Learner::Stage::axpy(const Stage& b, double h, const Stage& d) noexcept {
  x = b.x + h * d.x; y = b.y + h * d.y; w = b.w + h * d.w;
  a = b.a + h * d.a; p = b.p + h * d.p; c = b.c + h * d.c;
}

Learner::Learner(const std::vector<int>& oscillators, const LearnerOptions& options)
    : options_(options) {
  if (oscillators.empty()) throw std::invalid_argument("a learner needs at least one channel");
  const int channels = static_cast<int>(oscillators.size());
  if (options.reference_channel < 0 || options.reference_channel >= channels)
    throw std::invalid_argument("reference_channel " + std::to_string(options.reference_channel) +
                                " is not a channel (0.." + std::to_string(channels - 1) + ")");
  first_.assign(channels + 1, 0);
  for (int c = 0; c < channels; ++c) {
    if (oscillators[c] < 0) throw std::invalid_argument("negative number of oscillators");
    first_[c + 1] = first_[c] + oscillators[c];
  }
  if (oscillators[options.reference_channel] < 1)
    throw std::invalid_argument("the reference channel needs at least one oscillator");
  const LearningGains& g = options.gains;
  for (double v : {g.gamma, g.mu, g.epsilon, g.eta, g.tau})
    if (!std::isfinite(v) || v < 0.0) throw std::invalid_argument("gains must be finite and >= 0");
  if (g.mu <= 0.0) throw std::invalid_argument("mu must be > 0");

  const int n = first_[channels];
  channel_.resize(n);
  for (int c = 0; c < channels; ++c)
    for (int i = first_[c]; i < first_[c + 1]; ++i) channel_[i] = c;
  reference_ = first_[options.reference_channel];

  for (Stage* s : {&state_, &start_, &stage_, &k1_, &k2_, &k3_, &k4_, &next_}) s->resize(n, channels);
  mean_.setZero(channels);
  scale_.setOnes(channels);
  output_.setZero(channels);
  error_.setZero(channels);
  for (auto& t : teach_) t.setZero(channels);
  start_.x.setConstant(std::sqrt(g.mu));
  start_.w.setConstant(1.0);
  reset();
}

Result Learner::set_frequencies(const Eigen::Ref<const Eigen::VectorXd>& w) noexcept {
  if (w.size() != oscillators()) return Result::SizeMismatch;
  if (!w.allFinite()) return Result::NonFiniteInput;
  if ((w.array() <= 0.0).any()) return Result::InvalidArgument;
  start_.x.setConstant(std::sqrt(options_.gains.mu));
  start_.y.setZero();
  start_.w = w;
  start_.a.setZero();
  start_.p.setZero();
  start_.c.setZero();
  reset();
  return Result::Ok;
}

Result Learner::set_state(const Eigen::Ref<const Eigen::VectorXd>& x, const Eigen::Ref<const Eigen::VectorXd>& y,
                          const Eigen::Ref<const Eigen::VectorXd>& w, const Eigen::Ref<const Eigen::VectorXd>& a,
                          const Eigen::Ref<const Eigen::VectorXd>& p,
                          const Eigen::Ref<const Eigen::VectorXd>& c) noexcept {
  const Eigen::Index n = oscillators();
  if (x.size() != n || y.size() != n || w.size() != n || a.size() != n || p.size() != n ||
      c.size() != channels())
    return Result::SizeMismatch;
  if (!x.allFinite() || !y.allFinite() || !w.allFinite() || !a.allFinite() || !p.allFinite() ||
      !c.allFinite())
    return Result::NonFiniteInput;
  start_.x = x; start_.y = y; start_.w = w; start_.a = a; start_.c = c;
  for (Eigen::Index i = 0; i < n; ++i) start_.p[i] = wrap_pi(p[i]);
  start_.p[reference_] = 0.0;
  reset();
  return Result::Ok;
}

Result Learner::set_normalization(const Eigen::Ref<const Eigen::VectorXd>& mean,
                                  const Eigen::Ref<const Eigen::VectorXd>& scale) noexcept {
  if (mean.size() != channels() || scale.size() != channels()) return Result::SizeMismatch;
  if (!mean.allFinite() || !scale.allFinite()) return Result::NonFiniteInput;
  if ((scale.array() <= 0.0).any()) return Result::InvalidArgument;
  mean_ = mean;
  scale_ = scale;
  output_stale_ = true;
  return Result::Ok;
}

void Learner::reset() noexcept {
  state_.assign(start_);
  time_ = 0.0;
  max_abs_frequency_ = state_.w.cwiseAbs().maxCoeff();
  output_stale_ = true;
}

double Learner::oscillator_phase(int i) const noexcept {
  return std::atan2(state_.x[i], -state_.y[i]);
}

void Learner::update_output() const noexcept {
  output_stale_ = false;
  const int channels = this->channels();
  for (int c = 0; c < channels; ++c) {
    double q = state_.c[c];
    for (int i = first_[c]; i < first_[c + 1]; ++i) q += state_.a[i] * state_.x[i];
    output_[c] = mean_[c] + scale_[c] * q;
  }
}

namespace {

// The per-oscillator part of the dynamics for one channel, a free function so that the
// restrict-qualified parameters tell the compiler the arrays do not alias (it vectorises).
void oscillator_derivatives(int n, double gamma, double mu, double epsF, double epsF_w, double eta_F, double tau,
                            double ratio_phase, const double* __restrict x, const double* __restrict y,
                            const double* __restrict w, const double* __restrict p, double* __restrict dx,
                            double* __restrict dy, double* __restrict dw, double* __restrict da,
                            double* __restrict dp) noexcept {
  for (int i = 0; i < n; ++i) {
    const double r2 = x[i] * x[i] + y[i] * y[i];
    const double r = std::max(std::sqrt(r2), kMinRadius);
    const double radial = gamma * (mu - r2);
    // sin(d_i - p_i) with d_i = A + p_i - th_i, A = (w_i/w_0) th_0 - p_i; th_i = atan2(x, -y)
    // so sin(th_i) = x / r, cos(th_i) = -y / r: one sin/cos pair, no atan2 per oscillator.
    const double A = w[i] * ratio_phase - p[i];
    double sin_a, cos_a;
    detail::sincos(A, &sin_a, &cos_a);
    const double sin_d = (sin_a * -y[i] - cos_a * x[i]) / r;
    dx[i] = radial * x[i] - w[i] * y[i] + epsF + tau * sin_d;
    dy[i] = radial * y[i] + w[i] * x[i];
    dw[i] = -epsF_w * y[i] / r;
    da[i] = eta_F * x[i];
    dp[i] = sin_d;
  }
}

}  // namespace

void Learner::derivative(const Stage& s, const double* teach, Stage& d) noexcept {
  const LearningGains& g = options_.gains;
  const int channels = this->channels();
  const int ref = reference_;
  const double th0 = std::atan2(s.x[ref], -s.y[ref]);
  double w_ref = s.w[ref];
  if (std::abs(w_ref) < kMinFrequency) w_ref = w_ref < 0.0 ? -kMinFrequency : kMinFrequency;
  const double ratio_phase = th0 / w_ref;  // (w_i / w_0) th_0 = w_i * ratio_phase
  const double w_gain = options_.adapt_frequency ? 1.0 : 0.0;  // held frequencies: w_i' = 0

  for (int c = 0; c < channels; ++c) {
    const int begin = first_[c], end = first_[c + 1];
    double q = s.c[c];
    for (int i = begin; i < end; ++i) q += s.a[i] * s.x[i];
    const double F = teach[c] - q;
    d.c[c] = g.eta * F;
    const double epsF = g.epsilon * F;
    oscillator_derivatives(end - begin, g.gamma, g.mu, epsF, w_gain * epsF, g.eta * F, g.tau, ratio_phase,
                           s.x.data() + begin, s.y.data() + begin, s.w.data() + begin, s.p.data() + begin,
                           d.x.data() + begin, d.y.data() + begin, d.w.data() + begin, d.a.data() + begin,
                           d.p.data() + begin);
    if (ref >= begin && ref < end) {  // the reference has no phase coupling
      const double x = s.x[ref], y = s.y[ref];
      d.x[ref] = g.gamma * (g.mu - (x * x + y * y)) * x - s.w[ref] * y + epsF;
      d.p[ref] = 0.0;
    }
  }
}

Result Learner::step(const Eigen::Ref<const Eigen::VectorXd>& teach, double dt) noexcept {
  if (teach.size() != channels()) return Result::SizeMismatch;
  const double* t = teach.data();
  return step(t, t, t, dt);
}

Result Learner::step(const double* tb, const double* tm, const double* te, double dt) noexcept {
  const int channels = this->channels();
  if (!(dt > 0.0) || !std::isfinite(dt)) return Result::InvalidArgument;
  if (max_abs_frequency_ * dt > kMaxPhaseStep) return Result::InvalidArgument;
  const bool rk4 = options_.integrator == Integrator::RK4;
  const double* raw[3] = {tb, tm, te};
  for (int k = 0; k < (rk4 ? 3 : 1); ++k) {
    for (int c = 0; c < channels; ++c) {
      const double v = raw[k][c];
      if (!std::isfinite(v)) return Result::NonFiniteInput;
      teach_[k][c] = (v - mean_[c]) / scale_[c];
    }
  }

  // The new state is built in next_ and swapped in (pointers only) once it is known to be
  // finite, so a diverged step leaves the state as it was without an undo copy.
  if (!rk4) {
    derivative(state_, teach_[0].data(), k1_);
    next_.axpy(state_, dt, k1_);
  } else {
    derivative(state_, teach_[0].data(), k1_);
    stage_.axpy(state_, 0.5 * dt, k1_);
    derivative(stage_, teach_[1].data(), k2_);
    stage_.axpy(state_, 0.5 * dt, k2_);
    derivative(stage_, teach_[1].data(), k3_);
    stage_.axpy(state_, dt, k3_);
    derivative(stage_, teach_[2].data(), k4_);
    const double h = dt / 6.0;
    next_.x = state_.x + h * (k1_.x + 2.0 * k2_.x + 2.0 * k3_.x + k4_.x);
    next_.y = state_.y + h * (k1_.y + 2.0 * k2_.y + 2.0 * k3_.y + k4_.y);
    next_.w = state_.w + h * (k1_.w + 2.0 * k2_.w + 2.0 * k3_.w + k4_.w);
    next_.a = state_.a + h * (k1_.a + 2.0 * k2_.a + 2.0 * k3_.a + k4_.a);
    next_.p = state_.p + h * (k1_.p + 2.0 * k2_.p + 2.0 * k3_.p + k4_.p);
    next_.c = state_.c + h * (k1_.c + 2.0 * k2_.c + 2.0 * k3_.c + k4_.c);
  }
  // One pass: wrap the phase offsets (p - 2 pi round(p / 2 pi), in [-pi, pi]), check that
  // everything is finite (a sum is finite only if every term is) and find max |w|.
  const int n = oscillators();
  double* __restrict p = next_.p.data();
  const double* __restrict x = next_.x.data();
  const double* __restrict y = next_.y.data();
  const double* __restrict w = next_.w.data();
  const double* __restrict a = next_.a.data();
  double sum = next_.c.sum(), w_max = 0.0;
  for (int i = 0; i < n; ++i) {
    p[i] -= kTwoPi * detail::round_nearest(p[i] * (1.0 / kTwoPi));
    sum += x[i] + y[i] + w[i] + a[i] + p[i];
    w_max = std::max(w_max, std::abs(w[i]));
  }
  if (!std::isfinite(sum)) return Result::Diverged;
  state_.swap(next_);
  max_abs_frequency_ = w_max;
  output_stale_ = true;
  time_ += dt;
  return Result::Ok;
}

Pattern make_pattern(const Learner& learner, const std::vector<std::string>& names,
                     const std::string& provenance, double min_amplitude) {
  const int channels = learner.channels();
  if (static_cast<int>(names.size()) != channels)
    throw std::invalid_argument("expected " + std::to_string(channels) + " channel names, got " +
                                std::to_string(names.size()));
  // An oscillator turning backwards (w < 0, which nothing in the dynamics forbids) outputs
  // sin(theta) with theta falling at |w|: the component sin(|w| t + pi - theta).
  auto speed = [&](int i) { return std::abs(learner.frequency()[i]); };
  auto forward_phase = [&](int i) {
    const double th = learner.oscillator_phase(i);
    return learner.frequency()[i] < 0.0 ? kPi - th : th;
  };
  const int ref = learner.reference_index();
  const double w0 = speed(ref);
  if (!(w0 > 0.0) || !std::isfinite(w0))
    throw std::invalid_argument("the reference oscillator has no frequency (" +
                                std::to_string(learner.frequency()[ref]) + " rad/s)");
  const double th0 = forward_phase(ref);
  std::vector<Channel> out(static_cast<size_t>(channels));
  for (int c = 0; c < channels; ++c) {
    const double scale = learner.normalization_scale()[c];
    Channel& ch = out[static_cast<size_t>(c)];
    ch.name = names[static_cast<size_t>(c)];
    ch.offset = learner.normalization_mean()[c] + scale * learner.offset()[c];
    std::map<int, std::complex<double>> phasors;  // harmonic -> amplitude * exp(i phase)
    for (int i = learner.channel_begin(c); i < learner.channel_begin(c) + learner.channel_size(c); ++i) {
      const double ratio = speed(i) / w0;
      const long k = std::lround(ratio);
      if (ratio < 0.5 || k < 1) continue;
      const double x = learner.x()[i], y = learner.y()[i];
      const double r = std::sqrt(x * x + y * y);
      const double amplitude = learner.amplitude()[i] * r * scale;
      const double phase = forward_phase(i) - static_cast<double>(k) * th0;
      phasors[static_cast<int>(k)] += amplitude * std::complex<double>(std::cos(phase), std::sin(phase));
    }
    for (const auto& [k, z] : phasors) {
      const double amplitude = std::abs(z);
      if (!(amplitude > min_amplitude)) continue;
      ch.components.push_back({k, amplitude, wrap_pi(std::arg(z))});
    }
  }
  return Pattern(w0, std::move(out), provenance);
}

}  // namespace pcpg
