// 02_learn_from_signal: learn a pattern from sampled joint angles with repeated suggestion
// learning, judge it, and save it.
//
//   02_learn_from_signal [PATTERN_OUT.json]
//
// The "recording" is generated: two shoulder joints sampled at 30 Hz (a depth camera's rate) for
// 20 s, a 0.9 Hz swing with a second harmonic, the arms in anti-phase, 0.01 rad of noise. The
// example
//  1. hands the samples to pcpg::learn_rsl (pcpg/rsl.hpp) with the default options,
//  2. prints what every round did (the round log the Python side reads from the provenance),
//  3. measures the learned pattern as docs/design.md does: the frequency error of the
//     fundamental and the waveform error of one cycle against the clean cycle
//     (pcpg::cycle_error, pcpg/metrics.hpp),
//  4. saves the pattern when a path is given (examples/cpp/01_playback.cpp plays that file).
//
// learn_rsl allocates and runs for a while: it belongs outside a control loop. The Python
// mirror, which loads a recording file first, is examples/02_learn_from_recording.py.
#include <cmath>
#include <cstdio>
#include <random>
#include <string>
#include <vector>

#include <pcpg/metrics.hpp>
#include <pcpg/pattern_io.hpp>
#include <pcpg/rsl.hpp>

namespace {

constexpr double kPi = 3.141592653589793;
constexpr double kHz = 0.9;
constexpr double kW = 2.0 * kPi * kHz;  // rad/s

/// The clean joint angles (rad) at t: channel 0 LShoulderPitch, channel 1 RShoulderPitch.
double clean(int channel, double t) {
  const double turn = channel == 0 ? 0.0 : kPi;  // the arms in anti-phase
  return 1.0 + 0.35 * std::sin(kW * t + turn) + 0.08 * std::sin(2.0 * (kW * t + turn) + 0.6);
}

}  // namespace

int main(int argc, char** argv) {
  // 1. The samples: times (T,) and values (T, channels), row-major, as a NumPy array would be.
  const std::vector<std::string> names = {"LShoulderPitch", "RShoulderPitch"};
  const int channels = static_cast<int>(names.size());
  const double rate = 30.0, duration = 20.0;
  const int samples = static_cast<int>(duration * rate) + 1;
  std::vector<double> times(static_cast<size_t>(samples));
  std::vector<double> values(static_cast<size_t>(samples * channels));
  std::mt19937 rng(1);
  std::normal_distribution<double> noise(0.0, 0.01);
  for (int k = 0; k < samples; ++k) {
    times[static_cast<size_t>(k)] = k / rate;
    for (int c = 0; c < channels; ++c)
      values[static_cast<size_t>(k * channels + c)] = clean(c, k / rate) + noise(rng);
  }
  const pcpg::SignalView signal{times.data(), values.data(), samples, channels};
  std::printf("signal: %d samples at %.0f Hz, %d joints, %.2f Hz generated\n", samples, rate, channels, kHz);

  // 2. Repeated suggestion learning with the default options (pcpg::RslOptions).
  pcpg::RslResult result;
  std::string message;
  const pcpg::Result r = pcpg::learn_rsl(signal, names, pcpg::RslOptions{}, &result, {}, &message,
                                         R"({"source": "examples/cpp/02_learn_from_signal.cpp"})");
  if (r != pcpg::Result::Ok) {  // no rhythm, too short, ...: the message says why
    std::fprintf(stderr, "nothing learned: %s (%s)\n", message.c_str(), pcpg::to_string(r));
    return 1;
  }
  std::printf("estimate from the recording: period %.4f s\n", result.estimate.period);
  for (const pcpg::RslRound& round : result.rounds)
    std::printf("round %d: fundamental %.4f Hz, error %.4f%s -- %s\n", round.index, round.fundamental / (2.0 * kPi),
                round.error, round.index == result.best_round ? " (kept)" : "", round.decision.c_str());

  // 3. The pattern and its figures.
  const pcpg::Pattern& pattern = *result.pattern;
  for (int c = 0; c < pattern.channels(); ++c) {
    const pcpg::Channel& ch = pattern.channel(c);
    std::printf("  %-15s offset %+.4f rad", ch.name.c_str(), ch.offset);
    for (const pcpg::Component& k : ch.components) std::printf("  k=%d a=%.4f", k.harmonic, k.amplitude);
    std::printf("\n");
  }
  const double frequency_error = pattern.fundamental() / kW - 1.0;
  // The clean cycle at the phases 2 pi (i + 0.5) / bins of one period, one column per channel.
  const int bins = 128;
  Eigen::MatrixXd reference(bins, channels);
  for (int i = 0; i < bins; ++i)
    for (int c = 0; c < channels; ++c) reference(i, c) = clean(c, (i + 0.5) / bins / kHz);
  pcpg::CycleFit fit;
  if (pcpg::cycle_error(pattern, reference, {0, 1}, {}, &fit, &message) != pcpg::Result::Ok) {
    std::fprintf(stderr, "cycle_error: %s\n", message.c_str());
    return 1;
  }
  std::printf("frequency error %+.4f %%, waveform error %.4f (one cycle against the clean cycle)\n",
              100.0 * frequency_error, fit.error);

  // 4. The pattern file, the same format Python reads (Pattern.load).
  if (argc > 1) {
    if (pcpg::save_pattern(pattern, argv[1], &message) != pcpg::Result::Ok) {
      std::fprintf(stderr, "cannot save: %s\n", message.c_str());
      return 1;
    }
    std::printf("wrote %s\n", argv[1]);
  }
  return std::abs(frequency_error) < 0.005 && fit.error < 0.05 ? 0 : 1;
}
