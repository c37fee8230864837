// 01_playback: play a learned pattern in a 1 kHz control loop, as a controller would.
//
//   01_playback [PATTERN.json|-] [SECONDS]
//
// Loads the pattern file (written by Python's Pattern.save or by C++ save_pattern), or uses a
// built-in drumming-like pattern when none is given (or "-"). The loop runs at 1 kHz for a few seconds
// (default 4), speeds the rhythm up, shrinks and restores its amplitude while it runs, and
// prints the joint commands now and then and, at the end, the mean, 99th percentile and worst
// time of one control step (commands + generator step).
//
// The Python mirror is examples/01_playback.py.
//
// Real-time shape: everything that allocates (loading the file, the generator, the timing
// buffer) happens before the loop; inside it only allocation-free calls are made.
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <memory>
#include <string>
#include <thread>
#include <vector>

#include <pcpg/pattern_generator.hpp>
#include <pcpg/pattern_io.hpp>

namespace {

/// A two-joint drumming-like pattern at 1.2 Hz: shoulder swing with a sharper elbow beat.
std::shared_ptr<const pcpg::Pattern> builtin_pattern() {
  std::vector<pcpg::Channel> channels = {
      {"RShoulderPitch", 0.9, {{1, 0.30, 0.0}, {2, 0.06, -1.2}}},
      {"RElbowRoll", 0.8, {{1, 0.25, 1.4}, {2, 0.10, 0.3}, {3, 0.04, -0.5}}},
  };
  return std::make_shared<const pcpg::Pattern>(2.0 * 3.141592653589793 * 1.2, std::move(channels),
                                               R"({"source": "examples/cpp/01_playback.cpp"})");
}

}  // namespace

int main(int argc, char** argv) {
  std::shared_ptr<const pcpg::Pattern> pattern;
  if (argc > 1 && std::string(argv[1]) != "-") {
    std::string message;
    const pcpg::Result r = pcpg::load_pattern(argv[1], &pattern, &message);
    if (r != pcpg::Result::Ok) {
      std::fprintf(stderr, "cannot use the pattern: %s (%s)\n", message.c_str(), pcpg::to_string(r));
      return 1;
    }
    std::printf("pattern %s: ", argv[1]);
  } else {
    pattern = builtin_pattern();
    std::printf("built-in pattern: ");
  }
  const double seconds = argc > 2 ? std::atof(argv[2]) : 4.0;
  if (!(seconds > 0.0)) {
    std::fprintf(stderr, "usage: %s [PATTERN.json|-] [SECONDS > 0]\n", argv[0]);
    return 2;
  }
  std::printf("%d channels, %.3f Hz, %d components\n", pattern->channels(),
              pattern->fundamental() / (2.0 * 3.141592653589793), pattern->total_components());

  // Hard real-time mode: the capacity is fixed at construction; load() of any pattern within it
  // (a new one from the learner, say) never allocates.
  constexpr double dt = 1e-3;  // s, 1 kHz
  pcpg::PatternGenerator generator(
      pcpg::GeneratorCapacity{pattern->channels(), pattern->total_components(), pattern->max_harmonic()}, dt);
  if (generator.load(pattern) != pcpg::Result::Ok) return 1;

  const long steps = static_cast<long>(seconds / dt);
  std::vector<double> step_time(static_cast<size_t>(steps));  // ns, preallocated
  int failures = 0;

  using clock = std::chrono::steady_clock;
  auto next = clock::now();
  for (long k = 0; k < steps; ++k) {
    const double t = static_cast<double>(k) * dt;
    const auto begin = clock::now();
    // Live commands: faster from 1 s, smaller from 2 s, back to normal from 3 s (cycling).
    const long tick = k % 4000;
    if (tick == 1000) failures += generator.set_frequency_scale(1.5) != pcpg::Result::Ok;
    if (tick == 2000) failures += generator.set_amplitude_scale(0.5) != pcpg::Result::Ok;
    if (tick == 3000) {
      failures += generator.set_frequency_scale(1.0) != pcpg::Result::Ok;
      failures += generator.set_amplitude_scale(1.0) != pcpg::Result::Ok;
    }
    failures += generator.step() != pcpg::Result::Ok;
    const auto q = generator.position();  // joint commands for the servo (rad)
    const auto end = clock::now();
    step_time[static_cast<size_t>(k)] = std::chrono::duration<double, std::nano>(end - begin).count();

    if (k % 500 == 0) {  // printing is I/O: a real controller hands this to another thread
      std::printf("t=%5.2f s  phase=%5.3f  f=%5.3f Hz ", t, generator.phase(),
                  generator.frequency() / (2.0 * 3.141592653589793));
      for (int c = 0; c < q.size(); ++c) std::printf(" %s=%+.4f", pattern->channel(c).name.c_str(), q[c]);
      std::printf("\n");
    }
    next += std::chrono::microseconds(1000);
    std::this_thread::sleep_until(next);
  }

  std::vector<double> sorted = step_time;
  std::sort(sorted.begin(), sorted.end());
  double mean = 0.0;
  for (double v : sorted) mean += v;
  mean /= static_cast<double>(sorted.size());
  const double p99 = sorted[static_cast<size_t>(0.99 * static_cast<double>(sorted.size() - 1))];
  std::printf("%ld steps at 1 kHz: step time mean %.3f us, p99 %.3f us, worst %.3f us\n", steps, mean / 1e3,
              p99 / 1e3, sorted.back() / 1e3);
  if (failures) {
    std::fprintf(stderr, "%d calls failed\n", failures);
    return 1;
  }
  return 0;
}
