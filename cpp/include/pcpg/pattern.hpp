// The learned Pattern: an immutable model shared by any number of generators.
//
//   Q_c(phi) = offset_c + sum_j amplitude_j sin(harmonic_j phi + phase_j)
//
// phi is the phase of the reference oscillator (rad); the fundamental w_0 (rad/s) is its speed.
#pragma once

#include <memory>
#include <string>
#include <vector>

#include "pcpg/result.hpp"

namespace pcpg {


struct Component {
  int harmonic = 1;        ///< integer ratio k to the fundamental (1 .. Pattern::kMaxHarmonic)
  double amplitude = 0.0;  ///< >= 0, in the channel's units (rad for joints)
  double phase = 0.0;      ///< rad, in (-pi, pi]
};

struct Channel {
  std::string name;
  double offset = 0.0;  ///< channel units
  std::vector<Component> components;
};

class Pattern {
 public:
  static constexpr int kFormatVersion = 1;
  /// Highest harmonic a pattern may hold (also the file format's limit).
  static constexpr int kMaxHarmonic = 100000;

  /// @throws std::invalid_argument naming the problem (fundamental <= 0, no channels, empty or
  ///         duplicate names, harmonic outside 1..kMaxHarmonic, negative or non-finite values).
  Pattern(double fundamental, std::vector<Channel> channels, std::string provenance = "{}");

  /// The same checks as the constructor, without throwing; message says what is wrong.
  static Result check(double fundamental, const std::vector<Channel>& channels, std::string* message);

  double fundamental() const noexcept { return fundamental_; }  ///< rad/s
  double period() const noexcept;                               ///< s
  int channels() const noexcept { return static_cast<int>(channels_.size()); }
  const Channel& channel(int c) const { return channels_.at(static_cast<size_t>(c)); }
  const std::vector<Channel>& all_channels() const noexcept { return channels_; }
  int channel_index(const std::string& name) const noexcept;  ///< -1 when absent
  int max_harmonic() const noexcept;
  int total_components() const noexcept;
  int max_components() const noexcept;  ///< largest number of components in one channel
  /// Provenance as JSON text (source, options, the learning log).
  const std::string& provenance() const noexcept { return provenance_; }

  /// Q_c(phi), phi in rad.
  double evaluate(int channel, double phase) const noexcept;

 private:
  double fundamental_;
  std::vector<Channel> channels_;
  std::string provenance_;
};

}  // namespace pcpg
