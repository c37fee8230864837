// Helpers shared by the binding files of pcpg._core: Result -> ValueError, NumPy arrays ->
// SignalView, and the one binding of a batch integrate() that every learner shares.
#pragma once

#include <pybind11/eigen.h>
#include <pybind11/functional.h>
#include <pybind11/pybind11.h>

#include <functional>
#include <string>

#include "pcpg/batch.hpp"

namespace pcpg_bindings {

namespace py = pybind11;
using RowMatrix = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;

/// Raises ValueError("what: message") for a non-Ok Result.
/// pcpg._core.CoreError (a ValueError), created once by the module (core.cpp); intentionally
/// never released, so that it outlives every use at interpreter exit.
inline PyObject*& core_error_type() {
  static PyObject* type = nullptr;
  return type;
}

/// Raises CoreError for a failed Result: str() is "what: message"; the attributes `result` (the
/// Result), `operation` (what) and `detail` (the message alone) carry it to Python without
/// parsing the text.
inline void check(pcpg::Result r, const std::string& what, const std::string& message = {}) {
  if (pcpg::ok(r)) return;
  const std::string detail = message.empty() ? pcpg::to_string(r) : message;
  py::object error = py::reinterpret_borrow<py::object>(core_error_type())(what + ": " + detail);
  error.attr("result") = py::cast(r);
  error.attr("operation") = what;
  error.attr("detail") = detail;
  PyErr_SetObject(core_error_type(), error.ptr());
  throw py::error_already_set();
}

/// A view of times (T,) and values (T, C) (C-ordered), which must outlive it.
inline pcpg::SignalView view(const Eigen::Ref<const Eigen::VectorXd>& times, const Eigen::Ref<const RowMatrix>& values) {
  if (values.rows() != times.size())
    throw py::value_error("times has " + std::to_string(times.size()) + " samples, values " +
                          std::to_string(values.rows()));
  return {times.data(), values.data(), static_cast<int>(values.rows()), static_cast<int>(values.cols())};
}

/// Binds `integrate` of a learner type (any with pcpg::integrate(Model&, ...)): the GIL is
/// released while it runs and taken back only for the progress callback.
template <class Model, class Class>
void def_integrate(Class& cls) {
  using namespace pybind11::literals;
  cls.def(
      "integrate",
      [](Model& model, const Eigen::Ref<const Eigen::VectorXd>& times, const Eigen::Ref<const RowMatrix>& values,
         double duration, double dt, double record_interval, double loop_start, double loop_length,
         const std::function<bool(double, double)>& progress, double progress_interval, double time_offset) {
        pcpg::SignalView s = view(times, values);
        pcpg::BatchOptions o;
        o.duration = duration;
        o.dt = dt;
        o.record_interval = record_interval;
        o.loop_start = loop_start;
        o.loop_length = loop_length;
        o.progress_interval = progress_interval;
        o.time_offset = time_offset;
        pcpg::History history;
        std::string message;
        pcpg::Result r;
        {
          py::gil_scoped_release release;
          pcpg::ProgressFunction callback;
          if (progress)
            callback = [&progress](double done, double total) {
              py::gil_scoped_acquire acquire;
              return progress(done, total);
            };
          r = integrate(model, s, o, &history, callback, &message);  // found by ADL in namespace pcpg
        }
        if (r == pcpg::Result::Cancelled) throw py::value_error("integrate: cancelled");
        check(r, "integrate", message);
        return history;
      },
      "times"_a, "values"_a, "duration"_a, "dt"_a = 1e-3, "record_interval"_a = 0.1, "loop_start"_a = 0.0,
      "loop_length"_a = 0.0, "progress"_a = nullptr, "progress_interval"_a = 1.0, "time_offset"_a = 0.0,
      "Integrates over the demonstration replayed as a loop; returns the decimated History.");
}

}  // namespace pcpg_bindings
