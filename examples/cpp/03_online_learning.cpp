// 03_online_learning: learn a live rhythmic signal sample by sample, then play it back.
//
//   03_online_learning
//
// A "sensor" delivers a joint angle at 1 kHz: q(t) = 0.3 + 0.5 sin(w t) + 0.2 sin(2 w t + 0.7)
// rad with w = 2 pi 0.8 rad/s. The example
//  1. buffers the first 2.5 s to normalise the signal (mean and amplitude, compute_normalization),
//  2. feeds every further sample to Learner::step (two adaptive Hopf oscillators, Euler, 1 ms),
//  3. declares convergence when every learned frequency has stayed within 2e-4 rad/s for 10 s,
//  4. freezes the learner into a Pattern (make_pattern), loads it into a PatternGenerator built
//     with a fixed capacity, starts it at the learner's phase and plays on, comparing the
//     playback with the live signal.
//
// The signal is simulated, so the loop runs faster than real time; with a real sensor each
// iteration is one tick of the 1 kHz loop. Learner::step and PatternGenerator::load/step never
// allocate; make_pattern does (it builds a Pattern) and belongs in a non-real-time thread, which
// hands the finished std::shared_ptr<const Pattern> to the control loop.
#include <chrono>
#include <cmath>
#include <cstdio>
#include <memory>
#include <vector>

#include <pcpg/batch.hpp>
#include <pcpg/learner.hpp>
#include <pcpg/pattern.hpp>
#include <pcpg/pattern_generator.hpp>

namespace {

constexpr double kPi = 3.141592653589793;
constexpr double kW = 2.0 * kPi * 0.8;  // rad/s
constexpr double dt = 1e-3;              // s

double sensor(double t) { return 0.3 + 0.5 * std::sin(kW * t) + 0.2 * std::sin(2.0 * kW * t + 0.7); }

}  // namespace

int main() {
  const auto wall_begin = std::chrono::steady_clock::now();

  // 1. Normalisation from a short buffer: one set of learning gains then fits any joint and unit.
  const int warmup = 2500;
  std::vector<double> times(warmup), values(warmup);
  for (int k = 0; k < warmup; ++k) {
    times[k] = k * dt;
    values[k] = sensor(times[k]);
  }
  const pcpg::Normalization norm = pcpg::compute_normalization({times.data(), values.data(), warmup, 1});
  std::printf("normalisation: mean %.4f rad, scale %.4f rad\n", norm.mean[0], norm.scale[0]);

  // 2. The learner: one channel with two oscillators, started below the true frequencies.
  pcpg::Learner learner({2});
  Eigen::VectorXd start(2);
  start << 4.0, 9.0;  // rad/s: suggestions (say from a quick spectrum of the buffer)
  if (learner.set_frequencies(start) != pcpg::Result::Ok ||
      learner.set_normalization(norm.mean, norm.scale) != pcpg::Result::Ok)
    return 1;

  // 3. Learn sample by sample; check the frequencies once per simulated second.
  const int window = 10;                      // s of stable frequencies needed
  const double tolerance = 2e-4;              // rad/s
  const long max_steps = 600000;              // give up after 600 s
  std::vector<Eigen::VectorXd> history(window + 1, Eigen::VectorXd::Zero(2));  // ring of 1 s snapshots
  Eigen::VectorXd teach(1);
  long k = warmup, checks = 0;
  bool converged = false;
  for (; k < max_steps && !converged; ++k) {
    teach[0] = sensor(static_cast<double>(k) * dt);
    const pcpg::Result r = learner.step(teach, dt);
    if (r != pcpg::Result::Ok) {
      std::fprintf(stderr, "learning step failed: %s\n", pcpg::to_string(r));
      return 1;
    }
    if ((k + 1) % 1000 != 0) continue;
    history[static_cast<size_t>(checks % (window + 1))] = learner.frequency();
    ++checks;
    if (checks % 20 == 0)
      std::printf("learning t=%5.0f s  w = %.5f, %.5f rad/s  |a| = %.4f, %.4f\n", learner.time(), learner.frequency()[0],
                  learner.frequency()[1], std::abs(learner.amplitude()[0]), std::abs(learner.amplitude()[1]));
    if (checks > window) {
      double spread = 0.0;
      for (const auto& a : history)
        for (const auto& b : history) spread = std::max(spread, (a - b).cwiseAbs().maxCoeff());
      converged = spread < tolerance;
    }
  }
  if (!converged) {
    std::fprintf(stderr, "no convergence within %.0f s\n", max_steps * dt);
    return 1;
  }
  std::printf("converged after %.1f s of learning: w = %.5f, %.5f rad/s (true %.5f, %.5f)\n", learner.time(),
              learner.frequency()[0], learner.frequency()[1], kW, 2.0 * kW);

  // 4. Freeze into a Pattern and play it in a generator of fixed capacity.
  const auto pattern = std::make_shared<const pcpg::Pattern>(
      pcpg::make_pattern(learner, {"RShoulderPitch"}, R"({"source": "examples/cpp/03_online_learning.cpp"})", 1e-3));
  const pcpg::Channel& ch = pattern->channel(0);
  std::printf("pattern: %.5f Hz, offset %.4f rad, components:", pattern->fundamental() / (2.0 * kPi), ch.offset);
  for (const auto& c : ch.components) std::printf("  k=%d a=%.4f phase=%+.4f", c.harmonic, c.amplitude, c.phase);
  std::printf("\n");

  pcpg::PatternGenerator generator(pcpg::GeneratorCapacity{4, 16, 8}, dt);
  const double phase = learner.oscillator_phase(learner.reference_index());  // continue in step
  if (generator.load(pattern) != pcpg::Result::Ok || generator.reset(phase) != pcpg::Result::Ok) return 1;
  double sum2 = 0.0, ref2 = 0.0, worst = 0.0;
  const long play = 5000;  // 5 s
  for (long j = 0; j < play; ++j, ++k) {
    generator.step();
    const double truth = sensor(static_cast<double>(k + 1) * dt);
    const double e = generator.position()[0] - truth;
    sum2 += e * e;
    ref2 += (truth - 0.3) * (truth - 0.3);
    worst = std::max(worst, std::abs(e));
  }
  const double nrmse = std::sqrt(sum2 / ref2);
  std::printf("playback vs live signal over %.0f s: RMS error %.2e rad (%.3f %% of the signal's RMS), worst %.2e rad\n",
              play * dt, std::sqrt(sum2 / play), 100.0 * nrmse, worst);
  const double wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - wall_begin).count();
  std::printf("wall time %.3f s\n", wall);
  return nrmse < 0.05 ? 0 : 1;
}
