// Real-time playback of a Pattern as a limit cycle.
//
// The generator runs the reference Hopf oscillator of the learned pattern,
//   rho' = gamma (1 - rho^2) rho,   phi' = Omega = s w_0,
// integrated exactly over each step (so there is no integration error and no drift), and the
// frozen components slaved to it (exact phase locking: component j runs at phase
// k_j phi + psi_j). The output of channel c is
//   q_c = O_c + A_c rho S_c(phi),   S_c(phi) = sum_j a_j sin(k_j phi + psi_j),
// with O_c = pattern offset + commanded offset. rho is the normalised radius: a perturbed or
// soft-started oscillator (rho != 1) returns to the cycle at the rate 2 gamma, and with it the
// output amplitude. The frequency scale s, amplitude scale A_c and offset command are followed
// through critically damped second-order filters (exact discretisation), so commands take
// effect smoothly: position and velocity stay continuous, acceleration stays bounded.
// Velocity and acceleration are the exact time derivatives of q_c along this motion.
#pragma once

#include <Eigen/Core>
#include <memory>
#include <vector>

#include "pcpg/pattern.hpp"
#include "pcpg/result.hpp"

namespace pcpg {

struct GeneratorOptions {
  double gamma = 8.0;                 ///< radial attraction of the cycle (1/s)
  double frequency_response = 4.0;    ///< filter rate of the frequency scale (1/s)
  double amplitude_response = 5.0;    ///< filter rate of amplitude scale and offset (1/s)
};

/// Capacity of a generator constructed for hard real time: loading any pattern within it, and
/// every other call but construction, allocates nothing.
struct GeneratorCapacity {
  int channels = 0;
  int components = 0;  ///< total over all channels
  int harmonic = 0;    ///< highest harmonic
};

class PatternGenerator {
 public:
  /// Largest phase step (rad) of the highest harmonic per dt, w_0 * s * k_max * dt: beyond it
  /// the sampled output aliases (fewer than 2 pi samples per cycle of that harmonic). Checked
  /// at construction and load() (s = 1) and by set_frequency_scale(), never in step().
  static constexpr double kMaxPhaseStep = 1.0;
  /// Largest amplitude scale and largest |offset command| (channel units): beyond them the
  /// outputs (acceleration grows with amplitude * (k w)^2) can overflow to infinity. Far above
  /// anything a robot joint accepts; refused with InvalidArgument, nothing changed.
  static constexpr double kMaxAmplitudeScale = 1e6;
  static constexpr double kMaxOffset = 1e6;

  /// Sized for this pattern. @throws std::invalid_argument for dt <= 0, a null pattern, or a
  /// pattern whose highest harmonic turns more than kMaxPhaseStep per dt (the message says
  /// the largest dt that works).
  PatternGenerator(std::shared_ptr<const Pattern> pattern, double dt, const GeneratorOptions& options = {});
  /// Empty generator with a fixed capacity; load() a pattern before stepping.
  PatternGenerator(const GeneratorCapacity& capacity, double dt, const GeneratorOptions& options = {});

  /// Loads a pattern (shared, not copied) and resets to phase 0 on the cycle with neutral
  /// commands. Allocation-free within the capacity; CapacityExceeded otherwise;
  /// InvalidArgument (nothing changed) when its highest harmonic turns more than
  /// kMaxPhaseStep per dt.
  Result load(std::shared_ptr<const Pattern> pattern) noexcept;
  /// Back to (phase, radius) with commands and filters at neutral (scale 1, offset 0).
  Result reset(double phase = 0.0, double radius = 1.0) noexcept;

  // Commands (targets of the filters).
  /// >= 0 (0 stops the cycle); InvalidArgument when scale * w_0 * k_max * dt > kMaxPhaseStep.
  Result set_frequency_scale(double scale) noexcept;
  Result set_amplitude_scale(double scale) noexcept;  ///< all channels, 0 .. kMaxAmplitudeScale
  Result set_amplitude_scale(int channel, double scale) noexcept;
  /// Added to the pattern offset; |offset| <= kMaxOffset.
  Result set_offset(int channel, double offset) noexcept;
  /// Moves the oscillator state: phase += dphase, radius = max(0, radius + dradius).
  Result perturb(double dphase, double dradius) noexcept;

  /// Advances one dt and updates the outputs. Allocation-free, never throws.
  Result step() noexcept;

  // Outputs, size channels(): position, velocity (per s), acceleration (per s^2).
  using ConstVector = Eigen::Map<const Eigen::VectorXd>;
  ConstVector position() const noexcept { return ConstVector(q_.data(), channels_); }
  ConstVector velocity() const noexcept { return ConstVector(qd_.data(), channels_); }
  ConstVector acceleration() const noexcept { return ConstVector(qdd_.data(), channels_); }
  double phase() const noexcept { return phi_; }    ///< reference phase in [0, 2 pi)
  double radius() const noexcept { return rho_; }   ///< normalised radius (1 on the cycle)
  double frequency() const noexcept;                ///< current Omega (rad/s)
  double time() const noexcept { return time_; }
  double dt() const noexcept { return dt_; }
  int channels() const noexcept { return channels_; }
  const std::shared_ptr<const Pattern>& pattern() const noexcept { return pattern_; }
  const GeneratorCapacity& capacity() const noexcept { return capacity_; }

 private:
  struct Filter {  // critically damped second order: value, rate, target
    double value = 1.0, rate = 0.0, target = 1.0;
    void hold(double v) noexcept { value = target = v; rate = 0.0; }
    /// Advances by h at rate lambda; returns the integral of value over the step.
    double advance(double lambda, double h) noexcept;
    double acceleration(double lambda) const noexcept {
      return -2.0 * lambda * rate - lambda * lambda * (value - target);
    }
  };
  void allocate(const GeneratorCapacity& capacity);
  static double max_frequency(const Pattern& pattern) noexcept;  // w_0 * max(1, k_max), rad/s
  void evaluate_outputs() noexcept;

  std::shared_ptr<const Pattern> pattern_;
  GeneratorOptions options_;
  GeneratorCapacity capacity_;
  double dt_;
  int channels_ = 0, components_ = 0, harmonic_ = 0;
  double phase_step_ = 0.0;  // w_0 * max(1, k_max) * dt of the loaded pattern (rad per step at scale 1)

  // Flattened components of the loaded pattern (capacity-sized).
  Eigen::VectorXi begin_;                 // (channels + 1) component ranges
  Eigen::VectorXi harmonic_of_;           // (components)
  Eigen::VectorXd amplitude_, cos_psi_, sin_psi_;  // (components)
  Eigen::VectorXd base_offset_;           // (channels) pattern offsets
  Eigen::VectorXd sin_k_, cos_k_;         // (harmonic + 1) sin(k phi), cos(k phi)

  // State.
  double phi_ = 0.0, rho_ = 1.0, time_ = 0.0;
  Filter frequency_;
  std::vector<Filter> amplitude_filter_, offset_filter_;  // (capacity channels)
  Eigen::VectorXd q_, qd_, qdd_;  // (capacity channels); the first channels() are valid
};

}  // namespace pcpg
