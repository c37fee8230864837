#include "pcpg/pattern.hpp"

#include <algorithm>
#include <cmath>
#include <set>
#include <stdexcept>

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

}  // namespace pcpg
