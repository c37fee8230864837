// The one loop behind every batch integrate(): checks, the looped window of the
// demonstration, interpolation at the integration rate, decimated records and progress.
// Internal to the core; each learner supplies its step and what it records.
#pragma once

#include <algorithm>
#include <cmath>
#include <sstream>
#include <string>
#include <vector>

#include "pcpg/batch.hpp"

namespace pcpg {
namespace detail {

inline void say(std::string* message, const std::string& text) {
  if (message) *message = text;
}

/// Sizes a History for `records` rows of `columns` columns (and `channels` offsets).
inline void size_history(History* h, long records, int columns, int channels) {
  h->time.setZero(records);
  h->frequency.setZero(records, columns);
  h->amplitude.setZero(records, columns);
  h->phase.setZero(records, columns);
  h->offset.setZero(records, channels);
}

/// Drives `step(begin, mid, end, dt) -> Result` over the looped signal for o.duration and calls
/// `record()` at the start and every o.record_interval (returns how many records were made).
/// `explain(Result)` adds a model-specific reason to a failed step's message; `model` names the
/// model in messages ("learner", "AFS").
template <class Step, class Record, class Explain>
Result drive_loop(const SignalView& signal, int channels, bool rk4, const BatchOptions& o, const char* model,
                  Step&& step, Record&& record, Explain&& explain, const ProgressFunction& progress,
                  std::string* message, long* records_made, long* records_planned,
                  const SampleFunction& on_sample = {}) {
  Result r = validate(signal, message);
  if (!ok(r)) return r;
  if (signal.channels != channels) {
    say(message, "the signal has " + std::to_string(signal.channels) + " channels, the " + model + " " +
                     std::to_string(channels));
    return Result::SizeMismatch;
  }
  if (!(o.dt > 0.0) || !std::isfinite(o.dt) || !(o.duration >= 0.0) || !std::isfinite(o.duration)) {
    say(message, "dt must be > 0 and duration >= 0");
    return Result::InvalidArgument;
  }
  const double available = signal.duration();
  const double begin = signal.times[0] + o.loop_start;
  const double length = o.loop_length > 0.0 ? o.loop_length : available - o.loop_start;
  if (o.loop_start < 0.0 || !(length > 0.0) || o.loop_start + length > available * (1.0 + 1e-12)) {
    std::ostringstream os;
    os << "loop window [" << o.loop_start << ", " << o.loop_start + length << "] s is outside the signal (0 to "
       << available << " s)";
    say(message, os.str());
    return Result::InvalidArgument;
  }
  const long steps = static_cast<long>(std::llround(o.duration / o.dt));
  const long record_every =
      o.record_interval > 0.0 ? std::max(1L, static_cast<long>(std::llround(o.record_interval / o.dt))) : 0;
  const long progress_every =
      o.progress_interval > 0.0 ? std::max(1L, static_cast<long>(std::llround(o.progress_interval / o.dt))) : 0;
  const long sample_every =
      on_sample && o.sample_interval > 0.0 ? std::max(1L, static_cast<long>(std::llround(o.sample_interval / o.dt))) : 0;
  const long sample_from = std::max(0L, static_cast<long>(std::llround(o.sample_start / o.dt)));
  *records_planned = record_every ? steps / record_every + 1 : 0;
  *records_made = 0;
  auto write = [&]() {
    if (record_every) {
      record(*records_made);
      ++*records_made;
    }
  };

  // The teaching signal is the demonstration's cubic spline (slopes computed here, once, unless
  // the caller brings them). Simulated time u maps to begin + fmod(u, length) in it.
  std::vector<double> own_slopes;
  SignalView taught = signal;
  if (!taught.slopes) {
    own_slopes.resize(static_cast<size_t>(signal.samples) * static_cast<size_t>(signal.channels));
    spline_slopes(signal, own_slopes.data());
    taught.slopes = own_slopes.data();
  }
  int hint = 0;
  auto sample = [&](double u, double* out) { interpolate(taught, begin + std::fmod(u, length), &hint, out); };
  Eigen::VectorXd tb(channels), tm(channels), te(channels);
  write();
  for (long k = 0; k < steps; ++k) {
    const double t = static_cast<double>(k) * o.dt;
    const double u = o.time_offset + t;
    sample(u, tb.data());
    if (rk4) {
      sample(u + 0.5 * o.dt, tm.data());
      sample(u + o.dt, te.data());
    }
    r = step(tb.data(), rk4 ? tm.data() : tb.data(), rk4 ? te.data() : tb.data(), o.dt);
    if (!ok(r)) {
      std::ostringstream os;
      os << model << " step at simulated time " << t << " s failed: " << to_string(r) << explain(r);
      say(message, os.str());
      return r;
    }
    if (record_every && (k + 1) % record_every == 0) write();
    if (sample_every && k + 1 > sample_from && (k + 1 - sample_from) % sample_every == 0)
      on_sample((k + 1 - sample_from) / sample_every - 1);
    if (progress && progress_every && (k + 1) % progress_every == 0) {
      if (!progress(static_cast<double>(k + 1) * o.dt, o.duration)) {
        say(message, "cancelled by the progress callback");
        return Result::Cancelled;
      }
    }
  }
  return Result::Ok;
}

/// Drops the History rows that were planned but not made.
inline void trim_history(History* h, long records) {
  h->time.conservativeResize(records);
  h->frequency.conservativeResize(records, h->frequency.cols());
  h->amplitude.conservativeResize(records, h->amplitude.cols());
  h->phase.conservativeResize(records, h->phase.cols());
  h->offset.conservativeResize(records, h->offset.cols());
}

}  // namespace detail
}  // namespace pcpg
