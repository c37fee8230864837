// Adaptive-frequency Hopf oscillator pools coupled by a negative mean field
// (Righetti & Ijspeert, "Programmable central pattern generators", ICRA 2006).
//
// One pool per channel; all channels are phase-locked to one reference oscillator, the first
// oscillator of the reference channel. For oscillator i of channel c (teaching signal P_c):
//
//   r_i  = sqrt(x_i^2 + y_i^2),  th_i = atan2(x_i, -y_i)
//   Q_c  = c_c + sum_{i in c} a_i x_i,   F_c = P_c - Q_c
//   d_i  = (w_i / w_0) th_0 - th_i
//   x_i' = gamma (mu - r_i^2) x_i - w_i y_i + eps F_c + tau sin(d_i - p_i)   (no tau term for 0)
//   y_i' = gamma (mu - r_i^2) y_i + w_i x_i
//   w_i' = -eps F_c y_i / r_i            (0 with LearnerOptions::adapt_frequency false)
//   a_i' = eta x_i F_c
//   p_i' = sin(d_i - p_i)                                                  (p_0 = 0)
//   c_c' = eta F_c
//
// The teaching signal is normalised per channel, P = (raw - mean) / scale, so that one set of
// gains serves radians, metres and any joint; the Pattern built from a learner undoes it.
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <vector>

#include "pcpg/integrator.hpp"
#include "pcpg/pattern.hpp"
#include "pcpg/result.hpp"

namespace pcpg {

/// Gains of the learning dynamics (dimensionless except where stated).
struct LearningGains {
  double gamma = 8.0;    ///< radial attraction of the Hopf limit cycle (1/s)
  double mu = 1.0;       ///< squared radius of the limit cycle
  double epsilon = 0.9;  ///< coupling of the error into x and into the frequency
  double eta = 0.5;      ///< learning rate of amplitudes and offset (1/s)
  double tau = 2.0;      ///< phase coupling to the reference oscillator (1/s)
};

struct LearnerOptions {
  LearningGains gains{};
  Integrator integrator = Integrator::Euler;
  int reference_channel = 0;  ///< the reference is oscillator 0 of this channel
  /// false: the frequencies are held (w_i' = 0); the error still pulls each oscillator's phase
  /// through eps F in x_i', and the amplitudes and offsets learn as ever.
  bool adapt_frequency = true;
};

/// Multi-channel oscillator pool. Construction allocates everything; step() allocates nothing,
/// throws nothing, takes no lock and does no I/O.
class Learner {
 public:
  /// @param oscillators  number of oscillators per channel (the reference channel needs >= 1).
  /// @throws std::invalid_argument for an empty or inconsistent configuration.
  Learner(const std::vector<int>& oscillators, const LearnerOptions& options = {});

  int channels() const noexcept { return static_cast<int>(first_.size()) - 1; }
  int oscillators() const noexcept { return static_cast<int>(state_.x.size()); }
  int channel_begin(int c) const noexcept { return first_[c]; }
  int channel_size(int c) const noexcept { return first_[c + 1] - first_[c]; }
  int channel_of(int i) const noexcept { return channel_[i]; }
  int reference_index() const noexcept { return reference_; }
  const LearnerOptions& options() const noexcept { return options_; }

  /// Start state: frequencies w (rad/s, size oscillators()); x = sqrt(mu), y = 0, a = 0, p = 0, c = 0.
  Result set_frequencies(const Eigen::Ref<const Eigen::VectorXd>& w) noexcept;
  /// Full start state (warm start). Sizes: oscillators() for x..p, channels() for c.
  Result set_state(const Eigen::Ref<const Eigen::VectorXd>& x, const Eigen::Ref<const Eigen::VectorXd>& y,
                   const Eigen::Ref<const Eigen::VectorXd>& w, const Eigen::Ref<const Eigen::VectorXd>& a,
                   const Eigen::Ref<const Eigen::VectorXd>& p,
                   const Eigen::Ref<const Eigen::VectorXd>& c) noexcept;
  /// Teaching signal normalisation per channel: P = (raw - mean) / scale, scale > 0.
  Result set_normalization(const Eigen::Ref<const Eigen::VectorXd>& mean,
                           const Eigen::Ref<const Eigen::VectorXd>& scale) noexcept;
  /// Back to the state last given by set_frequencies / set_state, time 0. Allocation-free.
  void reset() noexcept;

  /// One step of dt seconds with raw teaching values (size channels()), held over the step.
  Result step(const Eigen::Ref<const Eigen::VectorXd>& teach, double dt) noexcept;
  /// One step with raw teaching values at the start, middle and end of the step (each of size
  /// channels()); Euler uses only the first. Used by batch integration.
  Result step(const double* teach_begin, const double* teach_mid, const double* teach_end,
              double dt) noexcept;

  double time() const noexcept { return time_; }
  // State (normalised units). Sizes oscillators(), except offset(): channels().
  const Eigen::VectorXd& x() const noexcept { return state_.x; }
  const Eigen::VectorXd& y() const noexcept { return state_.y; }
  const Eigen::VectorXd& frequency() const noexcept { return state_.w; }
  const Eigen::VectorXd& amplitude() const noexcept { return state_.a; }
  const Eigen::VectorXd& phase_offset() const noexcept { return state_.p; }
  const Eigen::VectorXd& offset() const noexcept { return state_.c; }
  const Eigen::VectorXd& normalization_mean() const noexcept { return mean_; }
  const Eigen::VectorXd& normalization_scale() const noexcept { return scale_; }
  /// Phase th_i = atan2(x_i, -y_i) of oscillator i, in (-pi, pi].
  double oscillator_phase(int i) const noexcept;
  /// Learned output Q_c in raw units for the current state (size channels()).
  const Eigen::VectorXd& output() const noexcept {
    if (output_stale_) update_output();
    return output_;
  }

  /// Largest |w| dt that a step accepts (Euler and RK4 alike): 0.5 rad per step.
  static constexpr double kMaxPhaseStep = 0.5;

 private:
  struct Stage {
    Eigen::VectorXd x, y, w, a, p, c;
    void resize(int oscillators, int channels);
    void assign(const Stage& other) noexcept;              // same sizes, no allocation
    void swap(Stage& other) noexcept;                      // exchanges buffers, no allocation
    void axpy(const Stage& base, double h, const Stage& d) noexcept;  // *this = base + h d
  };
  void derivative(const Stage& s, const double* teach, Stage& d) noexcept;
  void update_output() const noexcept;

  LearnerOptions options_;
  std::vector<int> first_;    // first_[c] .. first_[c+1]-1: oscillators of channel c
  std::vector<int> channel_;  // channel of each oscillator
  int reference_ = 0;

  Stage state_;  // current state
  Stage start_;  // start state for reset()
  Eigen::VectorXd mean_, scale_;
  mutable Eigen::VectorXd output_;  // computed on demand from the state
  mutable bool output_stale_ = true;
  double max_abs_frequency_ = 0.0;  // of the current state, for the dt check
  Eigen::VectorXd teach_[3];  // normalised teaching values at the stages
  Eigen::VectorXd error_;     // F_c workspace
  Stage stage_, k1_, k2_, k3_, k4_, next_;  // RK4 workspace and the state being built
  double time_ = 0.0;
};

/// Builds the Pattern of a learner's current state. The fundamental is the reference
/// oscillator's frequency; oscillator i becomes harmonic k_i = round(w_i / w_0) with amplitude
/// |a_i| r_i (times the channel scale) and phase th_i - k_i th_0, so that at this instant the
/// pattern equals the learner's output. Components of one harmonic are summed as phasors;
/// oscillators below half the fundamental, and components with amplitude <= min_amplitude
/// (raw units), are left out.
/// @throws std::invalid_argument when names do not match the channels.
Pattern make_pattern(const Learner& learner, const std::vector<std::string>& names,
                     const std::string& provenance = "{}", double min_amplitude = 0.0);

}  // namespace pcpg
