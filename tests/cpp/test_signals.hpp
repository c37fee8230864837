// Generated signals for the C++ tests: a signal sampled from a function of time and channel.
#pragma once

#include <vector>

#include "pcpg/batch.hpp"

namespace pcpg_test {

struct Signal {
  std::vector<double> times, values;  // values: samples x channels, row-major
  int channels = 1;
  pcpg::SignalView view() const {
    return {times.data(), values.data(), static_cast<int>(times.size()), channels};
  }
};

/// f(t, c) at duration * rate samples from t = 0, `rate` per second.
template <class F>
Signal make(double duration, double rate, int channels, F f) {
  Signal s;
  s.channels = channels;
  const int n = static_cast<int>(duration * rate);
  for (int i = 0; i < n; ++i) {
    const double t = i / rate;
    s.times.push_back(t);
    for (int c = 0; c < channels; ++c) s.values.push_back(f(t, c));
  }
  return s;
}

}  // namespace pcpg_test
