#include "pcpg/pattern_generator.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <stdexcept>

#include "pcpg/math.hpp"

namespace pcpg {

double PatternGenerator::Filter::advance(double lambda, double h) noexcept {
  const double e = value - target, v = rate;
  const double E = std::exp(-lambda * h);
  const double b = v + lambda * e;
  const double integral = e * (1.0 - E) / lambda + b * (1.0 - E * (1.0 + lambda * h)) / (lambda * lambda);
  value = target + (e + b * h) * E;
  rate = (v - lambda * b * h) * E;
  return target * h + integral;
}

PatternGenerator::PatternGenerator(std::shared_ptr<const Pattern> pattern, double dt,
                                   const GeneratorOptions& options)
    : options_(options), dt_(dt) {
  if (!pattern) throw std::invalid_argument("PatternGenerator needs a pattern");
  if (!(dt > 0.0) || !std::isfinite(dt)) throw std::invalid_argument("dt must be a finite time > 0 s");
  if (!(options.gamma > 0.0) || !(options.frequency_response > 0.0) || !(options.amplitude_response > 0.0))
    throw std::invalid_argument("generator rates must be > 0");
  const double w_max = max_frequency(*pattern);
  if (!(w_max * dt <= kMaxPhaseStep)) {
    char text[200];
    std::snprintf(text, sizeof text,
                  "dt = %g s is too large for the highest harmonic (%.6g rad/s): use dt <= %.3g s", dt, w_max,
                  kMaxPhaseStep / w_max);
    throw std::invalid_argument(text);
  }
  allocate({pattern->channels(), pattern->total_components(), pattern->max_harmonic()});
  load(std::move(pattern));
}

double PatternGenerator::max_frequency(const Pattern& pattern) noexcept {
  return pattern.fundamental() * static_cast<double>(std::max(1, pattern.max_harmonic()));
}

PatternGenerator::PatternGenerator(const GeneratorCapacity& capacity, double dt, const GeneratorOptions& options)
    : options_(options), dt_(dt) {
  if (!(dt > 0.0) || !std::isfinite(dt)) throw std::invalid_argument("dt must be a finite time > 0 s");
  if (capacity.channels < 1 || capacity.components < 0 || capacity.harmonic < 0)
    throw std::invalid_argument("capacity needs >= 1 channel and non-negative sizes");
  if (capacity.harmonic > Pattern::kMaxHarmonic)
    throw std::invalid_argument("capacity.harmonic exceeds Pattern::kMaxHarmonic");
  if (!(options.gamma > 0.0) || !(options.frequency_response > 0.0) || !(options.amplitude_response > 0.0))
    throw std::invalid_argument("generator rates must be > 0");
  allocate(capacity);
}

void PatternGenerator::allocate(const GeneratorCapacity& capacity) {
  capacity_ = capacity;
  begin_.setZero(capacity.channels + 1);
  harmonic_of_.setZero(capacity.components);
  amplitude_.setZero(capacity.components);
  cos_psi_.setZero(capacity.components);
  sin_psi_.setZero(capacity.components);
  base_offset_.setZero(capacity.channels);
  sin_k_.setZero(capacity.harmonic + 1);
  cos_k_.setZero(capacity.harmonic + 1);
  amplitude_filter_.assign(static_cast<size_t>(capacity.channels), Filter{});
  offset_filter_.assign(static_cast<size_t>(capacity.channels), Filter{});
  q_.setZero(capacity.channels);
  qd_.setZero(capacity.channels);
  qdd_.setZero(capacity.channels);
}

Result PatternGenerator::load(std::shared_ptr<const Pattern> pattern) noexcept {
  if (!pattern) return Result::InvalidArgument;
  const double step = max_frequency(*pattern) * dt_;
  if (!(step <= kMaxPhaseStep)) return Result::InvalidArgument;  // would alias: refused before any change
  if (pattern->channels() > capacity_.channels || pattern->total_components() > capacity_.components ||
      pattern->max_harmonic() > capacity_.harmonic)
    return Result::CapacityExceeded;
  channels_ = pattern->channels();
  harmonic_ = pattern->max_harmonic();
  int j = 0;
  for (int c = 0; c < channels_; ++c) {
    const Channel& ch = pattern->all_channels()[static_cast<size_t>(c)];
    begin_[c] = j;
    base_offset_[c] = ch.offset;
    for (const Component& k : ch.components) {
      harmonic_of_[j] = k.harmonic;
      amplitude_[j] = k.amplitude;
      cos_psi_[j] = std::cos(k.phase);
      sin_psi_[j] = std::sin(k.phase);
      ++j;
    }
  }
  begin_[channels_] = j;
  components_ = j;
  phase_step_ = step;
  pattern_ = std::move(pattern);  // shared_ptr move: no allocation
  return reset();
}

Result PatternGenerator::reset(double phase, double radius) noexcept {
  if (!std::isfinite(phase) || !std::isfinite(radius)) return Result::NonFiniteInput;
  if (radius < 0.0) return Result::InvalidArgument;
  phi_ = wrap_two_pi(phase);
  rho_ = radius;
  time_ = 0.0;
  frequency_.hold(1.0);
  for (int c = 0; c < capacity_.channels; ++c) {
    amplitude_filter_[static_cast<size_t>(c)].hold(1.0);
    offset_filter_[static_cast<size_t>(c)].hold(0.0);
  }
  if (!pattern_) return Result::NotLoaded;
  evaluate_outputs();
  return Result::Ok;
}

double PatternGenerator::frequency() const noexcept {
  return pattern_ ? pattern_->fundamental() * frequency_.value : 0.0;
}

Result PatternGenerator::set_frequency_scale(double scale) noexcept {
  if (!std::isfinite(scale)) return Result::NonFiniteInput;
  if (scale < 0.0) return Result::InvalidArgument;
  if (pattern_ && !(scale * phase_step_ <= kMaxPhaseStep)) return Result::InvalidArgument;  // would alias
  frequency_.target = scale;
  return Result::Ok;
}

Result PatternGenerator::set_amplitude_scale(double scale) noexcept {
  if (!std::isfinite(scale)) return Result::NonFiniteInput;
  if (scale < 0.0 || scale > kMaxAmplitudeScale) return Result::InvalidArgument;
  for (int c = 0; c < channels_; ++c) amplitude_filter_[static_cast<size_t>(c)].target = scale;
  return Result::Ok;
}

Result PatternGenerator::set_amplitude_scale(int channel, double scale) noexcept {
  if (channel < 0 || channel >= channels_) return Result::InvalidArgument;
  if (!std::isfinite(scale)) return Result::NonFiniteInput;
  if (scale < 0.0 || scale > kMaxAmplitudeScale) return Result::InvalidArgument;
  amplitude_filter_[static_cast<size_t>(channel)].target = scale;
  return Result::Ok;
}

Result PatternGenerator::set_offset(int channel, double offset) noexcept {
  if (channel < 0 || channel >= channels_) return Result::InvalidArgument;
  if (!std::isfinite(offset)) return Result::NonFiniteInput;
  if (std::abs(offset) > kMaxOffset) return Result::InvalidArgument;
  offset_filter_[static_cast<size_t>(channel)].target = offset;
  return Result::Ok;
}

Result PatternGenerator::perturb(double dphase, double dradius) noexcept {
  if (!std::isfinite(dphase) || !std::isfinite(dradius)) return Result::NonFiniteInput;
  phi_ = wrap_two_pi(phi_ + dphase);
  rho_ = std::max(0.0, rho_ + dradius);
  if (pattern_) evaluate_outputs();
  return Result::Ok;
}

Result PatternGenerator::step() noexcept {
  if (!pattern_) return Result::NotLoaded;
  const double h = dt_;
  // Radius: exact solution of rho' = gamma (1 - rho^2) rho.
  if (rho_ > 0.0) {
    const double decay = std::exp(-2.0 * options_.gamma * h);
    rho_ = 1.0 / std::sqrt(1.0 + (1.0 / (rho_ * rho_) - 1.0) * decay);
  }
  // Phase: exact integral of Omega = w_0 s(t) over the step.
  const double turned = pattern_->fundamental() * frequency_.advance(options_.frequency_response, h);
  phi_ = wrap_two_pi(phi_ + turned);
  for (int c = 0; c < channels_; ++c) {
    amplitude_filter_[static_cast<size_t>(c)].advance(options_.amplitude_response, h);
    offset_filter_[static_cast<size_t>(c)].advance(options_.amplitude_response, h);
  }
  time_ += h;
  evaluate_outputs();
  return Result::Ok;
}

void PatternGenerator::evaluate_outputs() noexcept {
  // sin(k phi), cos(k phi) for k = 0..harmonic by the angle-addition recurrence.
  const double s1 = std::sin(phi_), c1 = std::cos(phi_);
  sin_k_[0] = 0.0;
  cos_k_[0] = 1.0;
  for (int k = 1; k <= harmonic_; ++k) {
    sin_k_[k] = sin_k_[k - 1] * c1 + cos_k_[k - 1] * s1;
    cos_k_[k] = cos_k_[k - 1] * c1 - sin_k_[k - 1] * s1;
  }
  const double w0 = pattern_->fundamental();
  const double omega = w0 * frequency_.value;
  const double omega_rate = w0 * frequency_.rate;
  const double g = options_.gamma;
  const double rho = rho_;
  const double rho_d = g * (1.0 - rho * rho) * rho;
  const double rho_dd = g * (1.0 - 3.0 * rho * rho) * rho_d;
  const double lambda = options_.amplitude_response;
  for (int c = 0; c < channels_; ++c) {
    double S = 0.0, S1 = 0.0, S2 = 0.0;
    for (int j = begin_[c]; j < begin_[c + 1]; ++j) {
      const int k = harmonic_of_[j];
      const double sn = sin_k_[k] * cos_psi_[j] + cos_k_[k] * sin_psi_[j];  // sin(k phi + psi)
      const double cs = cos_k_[k] * cos_psi_[j] - sin_k_[k] * sin_psi_[j];  // cos(k phi + psi)
      const double a = amplitude_[j];
      S += a * sn;
      S1 += a * k * cs;
      S2 -= a * k * k * sn;
    }
    const Filter& A = amplitude_filter_[static_cast<size_t>(c)];
    const Filter& O = offset_filter_[static_cast<size_t>(c)];
    const double A_dd = A.acceleration(lambda), O_dd = O.acceleration(lambda);
    const double shape = rho * S;                                  // rho S
    const double shape_d = rho_d * S + rho * S1 * omega;           // d/dt (rho S)
    const double shape_dd = rho_dd * S + 2.0 * rho_d * S1 * omega + rho * (S2 * omega * omega + S1 * omega_rate);
    q_[c] = base_offset_[c] + O.value + A.value * shape;
    qd_[c] = O.rate + A.rate * shape + A.value * shape_d;
    qdd_[c] = O_dd + A_dd * shape + 2.0 * A.rate * shape_d + A.value * shape_dd;
  }
}

}  // namespace pcpg
