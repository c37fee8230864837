#include "pcpg/pattern.hpp"

#include <algorithm>
#include <cmath>
#include <complex>
#include <map>
#include <set>
#include <stdexcept>

#include "pcpg/learner.hpp"
#include "pcpg/math.hpp"

namespace pcpg {

Result Pattern::check(double fundamental, const std::vector<Channel>& channels, std::string* message) {
  auto fail = [&](const std::string& text) {
    if (message) *message = text;
    return Result::InvalidArgument;
  };
  if (!std::isfinite(fundamental) || !(fundamental > 0.0))
    return fail("fundamental must be a finite frequency > 0 rad/s");
  if (channels.empty()) return fail("a pattern needs at least one channel");
  std::set<std::string> names;
  for (size_t c = 0; c < channels.size(); ++c) {
    const Channel& ch = channels[c];
    const std::string where = "channels[" + std::to_string(c) + "]";
    if (ch.name.empty()) return fail(where + ".name is empty");
    if (!names.insert(ch.name).second) return fail(where + ".name '" + ch.name + "' is used twice");
    if (!std::isfinite(ch.offset)) return fail(where + ".offset is not finite");
    for (size_t j = 0; j < ch.components.size(); ++j) {
      const Component& k = ch.components[j];
      const std::string at = where + ".components[" + std::to_string(j) + "]";
      if (k.harmonic < 1 || k.harmonic > kMaxHarmonic)
        return fail(at + ".harmonic must be an integer between 1 and " + std::to_string(kMaxHarmonic));
      if (!std::isfinite(k.amplitude) || k.amplitude < 0.0)
        return fail(at + ".amplitude must be finite and >= 0");
      if (!std::isfinite(k.phase)) return fail(at + ".phase is not finite");
    }
  }
  return Result::Ok;
}

Pattern::Pattern(double fundamental, std::vector<Channel> channels, std::string provenance)
    : fundamental_(fundamental), channels_(std::move(channels)), provenance_(std::move(provenance)) {
  std::string message;
  if (!ok(check(fundamental_, channels_, &message))) throw std::invalid_argument(message);
  for (Channel& ch : channels_)
    for (Component& k : ch.components) k.phase = wrap_pi(k.phase);
}

double Pattern::period() const noexcept { return kTwoPi / fundamental_; }

int Pattern::channel_index(const std::string& name) const noexcept {
  for (size_t c = 0; c < channels_.size(); ++c)
    if (channels_[c].name == name) return static_cast<int>(c);
  return -1;
}

int Pattern::max_harmonic() const noexcept {
  int k = 0;
  for (const Channel& ch : channels_)
    for (const Component& j : ch.components) k = std::max(k, j.harmonic);
  return k;
}

int Pattern::total_components() const noexcept {
  int n = 0;
  for (const Channel& ch : channels_) n += static_cast<int>(ch.components.size());
  return n;
}

int Pattern::max_components() const noexcept {
  int n = 0;
  for (const Channel& ch : channels_) n = std::max(n, static_cast<int>(ch.components.size()));
  return n;
}

double Pattern::evaluate(int channel, double phase) const noexcept {
  const Channel& ch = channels_[static_cast<size_t>(channel)];
  double q = ch.offset;
  for (const Component& k : ch.components) q += k.amplitude * std::sin(k.harmonic * phase + k.phase);
  return q;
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
