// pcpg._core: bindings of the adaptive Fourier series oscillator (pcpg/afs.hpp). Thin, keyword
// arguments, non-Ok Results become ValueError with the core's message. Registered by bind_afs(),
// called from core.cpp after History, Pattern and Integrator exist.
#include <pybind11/eigen.h>
#include <pybind11/functional.h>
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include <memory>
#include <sstream>

#include "common.hpp"
#include "pcpg/afs.hpp"
#include "pcpg/batch.hpp"

namespace py = pybind11;
using namespace pybind11::literals;

namespace {

using pcpg_bindings::RowMatrix;
using pcpg_bindings::check;
using pcpg_bindings::view;

}  // namespace

void bind_afs(py::module_& m) {
  py::class_<pcpg::AfsOptions>(m, "AfsOptions", "Options of the AFS baseline (pcpg/afs.hpp); the defaults are the core's")
      .def(py::init<>())
      .def_readwrite("harmonics", &pcpg::AfsOptions::harmonics)
      .def_readwrite("coupling", &pcpg::AfsOptions::coupling)
      .def_readwrite("learning_rate", &pcpg::AfsOptions::learning_rate)
      .def_readwrite("integrator", &pcpg::AfsOptions::integrator)
      .def_readwrite("reference_channel", &pcpg::AfsOptions::reference_channel);

  auto cls = py::class_<pcpg::AdaptiveFourier>(m, "AdaptiveFourier",
                                    "Adaptive frequency phase oscillator with adaptive Fourier series "
                                    "(Petric, Gams, Ijspeert and Zlajpah, IJRR 2011)")
      .def(py::init<int, const pcpg::AfsOptions&>(), "channels"_a, "options"_a = pcpg::AfsOptions{})
      .def_property_readonly("channels", &pcpg::AdaptiveFourier::channels)
      .def_property_readonly("harmonics", &pcpg::AdaptiveFourier::harmonics)
      .def_property_readonly("coupling", [](const pcpg::AdaptiveFourier& a) { return a.options().coupling; })
      .def_property_readonly("learning_rate",
                             [](const pcpg::AdaptiveFourier& a) { return a.options().learning_rate; })
      .def_property_readonly("reference_channel",
                             [](const pcpg::AdaptiveFourier& a) { return a.options().reference_channel; })
      .def_property_readonly("time", &pcpg::AdaptiveFourier::time)
      .def_property_readonly("phase", &pcpg::AdaptiveFourier::phase)
      .def_property_readonly("frequency", &pcpg::AdaptiveFourier::frequency)
      .def_property_readonly("alpha", [](const pcpg::AdaptiveFourier& a) { return Eigen::MatrixXd(a.alpha()); })
      .def_property_readonly("beta", [](const pcpg::AdaptiveFourier& a) { return Eigen::MatrixXd(a.beta()); })
      .def_property_readonly("output", &pcpg::AdaptiveFourier::output)
      .def_property_readonly("normalization_mean", &pcpg::AdaptiveFourier::normalization_mean)
      .def_property_readonly("normalization_scale", &pcpg::AdaptiveFourier::normalization_scale)
      .def("set_start", [](pcpg::AdaptiveFourier& a, double frequency, double phase) {
        check(a.set_start(frequency, phase), "set_start", "frequency must be finite and > 0, phase finite");
      }, "frequency"_a, "phase"_a = 0.0)
      .def("set_state", [](pcpg::AdaptiveFourier& a, double phase, double frequency, const Eigen::MatrixXd& alpha,
                           const Eigen::MatrixXd& beta) {
        check(a.set_state(phase, frequency, alpha, beta), "set_state");
      }, "phase"_a, "frequency"_a, "alpha"_a, "beta"_a)
      .def("set_normalization", [](pcpg::AdaptiveFourier& a, const Eigen::VectorXd& mean, const Eigen::VectorXd& scale) {
        check(a.set_normalization(mean, scale), "set_normalization");
      }, "mean"_a, "scale"_a)
      .def("reset", &pcpg::AdaptiveFourier::reset)
      .def("step", [](pcpg::AdaptiveFourier& a, const Eigen::VectorXd& teach, double dt) {
        check(a.step(teach, dt), "step");
      }, "teach"_a, "dt"_a)
      .def("__repr__", [](const pcpg::AdaptiveFourier& a) {
        std::ostringstream os;
        os << "<pcpg._core.AdaptiveFourier channels=" << a.channels() << " harmonics=" << a.harmonics()
           << " frequency=" << a.frequency() << " rad/s time=" << a.time() << " s>";
        return os.str();
      });
  pcpg_bindings::def_integrate<pcpg::AdaptiveFourier>(cls);

  m.def("make_afs_pattern",
        [](const pcpg::AdaptiveFourier& a, const std::vector<std::string>& names, const std::string& provenance,
           double min_amplitude) {
          return std::make_shared<pcpg::Pattern>(pcpg::make_afs_pattern(a, names, provenance, min_amplitude));
        },
        "afs"_a, "names"_a, "provenance"_a = "{}", "min_amplitude"_a = 0.0);
}
