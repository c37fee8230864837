// pcpg._core: thin bindings of the C++ core. NumPy in, NumPy out, keyword arguments.
// Non-Ok Results become ValueError with the core's message; no logic lives here.
#include <pybind11/eigen.h>
#include <pybind11/functional.h>
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include <sstream>

#include "common.hpp"
#include "pcpg/pcpg.hpp"

namespace py = pybind11;
using namespace pybind11::literals;

namespace {

using pcpg_bindings::check;
using pcpg_bindings::RowMatrix;
using pcpg_bindings::view;

/// learn_rsl's return value in Python: the core's result code and message beside its result.
struct RslOutcome {
  pcpg::Result status = pcpg::Result::Ok;
  std::string message;
  pcpg::RslResult result;
};

py::tuple components_array(const pcpg::Channel& ch) {
  py::array_t<double> a({static_cast<py::ssize_t>(ch.components.size()), static_cast<py::ssize_t>(3)});
  auto m = a.mutable_unchecked<2>();
  for (size_t j = 0; j < ch.components.size(); ++j) {
    m(j, 0) = ch.components[j].harmonic;
    m(j, 1) = ch.components[j].amplitude;
    m(j, 2) = ch.components[j].phase;
  }
  return py::make_tuple(ch.name, ch.offset, a);
}

}  // namespace

PYBIND11_MODULE(_core, m) {
  m.doc() = "C++ core of pcpg (oscillator pools, patterns, real-time generator)";
  m.attr("PATTERN_FORMAT_VERSION") = pcpg::Pattern::kFormatVersion;
  pcpg_bindings::core_error_type() = PyErr_NewExceptionWithDoc(
      "pcpg._core.CoreError",
      "A call into the core failed: result (a Result), operation, and detail (the core's message).",
      PyExc_ValueError, nullptr);
  m.attr("CoreError") = py::handle(pcpg_bindings::core_error_type());

  py::enum_<pcpg::Result>(m, "Result")
      .value("OK", pcpg::Result::Ok)
      .value("NON_FINITE_INPUT", pcpg::Result::NonFiniteInput)
      .value("INVALID_ARGUMENT", pcpg::Result::InvalidArgument)
      .value("SIZE_MISMATCH", pcpg::Result::SizeMismatch)
      .value("CAPACITY_EXCEEDED", pcpg::Result::CapacityExceeded)
      .value("DIVERGED", pcpg::Result::Diverged)
      .value("NOT_LOADED", pcpg::Result::NotLoaded)
      .value("CANCELLED", pcpg::Result::Cancelled)
      .value("FILE_ERROR", pcpg::Result::FileError)
      .value("PARSE_ERROR", pcpg::Result::ParseError)
      .value("VERSION_ERROR", pcpg::Result::VersionError)
      .value("NO_RHYTHM", pcpg::Result::NoRhythm)
      .value("TOO_SHORT", pcpg::Result::TooShort);

  py::enum_<pcpg::Integrator>(m, "Integrator")
      .value("EULER", pcpg::Integrator::Euler)
      .value("RK4", pcpg::Integrator::RK4);

  py::class_<pcpg::LearningGains>(m, "LearningGains")
      .def(py::init([](double gamma, double mu, double epsilon, double eta, double tau) {
             return pcpg::LearningGains{gamma, mu, epsilon, eta, tau};
           }),
           "gamma"_a = 8.0, "mu"_a = 1.0, "epsilon"_a = 0.9, "eta"_a = 0.5, "tau"_a = 2.0)
      .def_readwrite("gamma", &pcpg::LearningGains::gamma)
      .def_readwrite("mu", &pcpg::LearningGains::mu)
      .def_readwrite("epsilon", &pcpg::LearningGains::epsilon)
      .def_readwrite("eta", &pcpg::LearningGains::eta)
      .def_readwrite("tau", &pcpg::LearningGains::tau)
      .def("__repr__", [](const pcpg::LearningGains& g) {
        std::ostringstream os;
        os << "LearningGains(gamma=" << g.gamma << ", mu=" << g.mu << ", epsilon=" << g.epsilon
           << ", eta=" << g.eta << ", tau=" << g.tau << ")";
        return os.str();
      });

  py::class_<pcpg::History>(m, "History")
      .def_readonly("time", &pcpg::History::time)
      .def_readonly("frequency", &pcpg::History::frequency)
      .def_readonly("amplitude", &pcpg::History::amplitude)
      .def_readonly("phase", &pcpg::History::phase)
      .def_readonly("offset", &pcpg::History::offset);

  auto learner_class = py::class_<pcpg::Learner>(m, "Learner")
      .def(py::init([](const std::vector<int>& oscillators, const pcpg::LearningGains& gains,
                       pcpg::Integrator integrator, int reference_channel, bool adapt_frequency) {
             return pcpg::Learner(oscillators,
                                  pcpg::LearnerOptions{gains, integrator, reference_channel, adapt_frequency});
           }),
           "oscillators"_a, "gains"_a = pcpg::LearningGains{}, "integrator"_a = pcpg::Integrator::Euler,
           "reference_channel"_a = 0, "adapt_frequency"_a = true)
      .def_property_readonly("channels", &pcpg::Learner::channels)
      .def_property_readonly("oscillators", &pcpg::Learner::oscillators)
      .def_property_readonly("reference_index", &pcpg::Learner::reference_index)
      .def("channel_slice", [](const pcpg::Learner& l, int c) {
        if (c < 0 || c >= l.channels()) throw py::index_error("no channel " + std::to_string(c));
        return py::slice(l.channel_begin(c), l.channel_begin(c) + l.channel_size(c), 1);
      }, "channel"_a)
      .def_property_readonly("time", &pcpg::Learner::time)
      .def_property_readonly("x", &pcpg::Learner::x)
      .def_property_readonly("y", &pcpg::Learner::y)
      .def_property_readonly("frequency", &pcpg::Learner::frequency)
      .def_property_readonly("amplitude", &pcpg::Learner::amplitude)
      .def_property_readonly("phase_offset", &pcpg::Learner::phase_offset)
      .def_property_readonly("offset", &pcpg::Learner::offset)
      .def_property_readonly("output", &pcpg::Learner::output)
      .def_property_readonly("normalization_mean", &pcpg::Learner::normalization_mean)
      .def_property_readonly("normalization_scale", &pcpg::Learner::normalization_scale)
      .def("oscillator_phase", &pcpg::Learner::oscillator_phase, "index"_a)
      .def("set_frequencies", [](pcpg::Learner& l, const Eigen::VectorXd& w) {
        check(l.set_frequencies(w), "set_frequencies");
      }, "frequencies"_a)
      .def("set_state", [](pcpg::Learner& l, const Eigen::VectorXd& x, const Eigen::VectorXd& y,
                           const Eigen::VectorXd& w, const Eigen::VectorXd& a, const Eigen::VectorXd& p,
                           const Eigen::VectorXd& c) { check(l.set_state(x, y, w, a, p, c), "set_state"); },
           "x"_a, "y"_a, "frequency"_a, "amplitude"_a, "phase_offset"_a, "offset"_a)
      .def("set_normalization", [](pcpg::Learner& l, const Eigen::VectorXd& mean, const Eigen::VectorXd& scale) {
        check(l.set_normalization(mean, scale), "set_normalization");
      }, "mean"_a, "scale"_a)
      .def("reset", &pcpg::Learner::reset)
      .def("step", [](pcpg::Learner& l, const Eigen::VectorXd& teach, double dt) {
        check(l.step(teach, dt), "step");
      }, "teach"_a, "dt"_a)
      .def("__repr__", [](const pcpg::Learner& l) {
        std::ostringstream os;
        os << "<pcpg._core.Learner channels=" << l.channels() << " oscillators=" << l.oscillators()
           << " time=" << l.time() << " s>";
        return os.str();
      });
  learner_class.attr("MAX_PHASE_STEP") = pcpg::Learner::kMaxPhaseStep;
  pcpg_bindings::def_integrate<pcpg::Learner>(learner_class);

  m.def("compute_normalization",
        [](const Eigen::Ref<const Eigen::VectorXd>& times, const Eigen::Ref<const RowMatrix>& values) {
          pcpg::SignalView s = view(times, values);
          std::string message;
          check(pcpg::validate(s, &message), "signal", message);
          pcpg::Normalization n = pcpg::compute_normalization(s);
          Eigen::Array<bool, Eigen::Dynamic, 1> constant = n.constant;
          return py::make_tuple(n.mean, n.scale, constant);
        },
        "times"_a, "values"_a);

  py::class_<pcpg::PeriodOptions>(m, "PeriodOptions")
      .def(py::init<>())
      .def_readwrite("band_low", &pcpg::PeriodOptions::band_low)
      .def_readwrite("band_high", &pcpg::PeriodOptions::band_high)
      .def_readwrite("min_prominence", &pcpg::PeriodOptions::min_prominence)
      .def_readwrite("near_highest", &pcpg::PeriodOptions::near_highest)
      .def_readwrite("max_lag_fraction", &pcpg::PeriodOptions::max_lag_fraction)
      .def_readwrite("points_per_fastest_period", &pcpg::PeriodOptions::points_per_fastest_period)
      .def_readwrite("refine_range", &pcpg::PeriodOptions::refine_range)
      .def_readwrite("fit_harmonics", &pcpg::PeriodOptions::fit_harmonics)
      .def_readwrite("carrier_weight", &pcpg::PeriodOptions::carrier_weight);

  py::class_<pcpg::PeriodEstimate>(m, "PeriodEstimate")
      .def_readonly("found", &pcpg::PeriodEstimate::found)
      .def_readonly("period", &pcpg::PeriodEstimate::period)
      .def_readonly("strength", &pcpg::PeriodEstimate::strength)
      .def_readonly("share", &pcpg::PeriodEstimate::share)
      .def_readonly("cycles", &pcpg::PeriodEstimate::cycles)
      .def_readonly("duration", &pcpg::PeriodEstimate::duration)
      .def_readonly("channel_periodicity", &pcpg::PeriodEstimate::channel_periodicity)
      .def_readonly("channel_weight", &pcpg::PeriodEstimate::channel_weight)
      .def_readonly("carriers", &pcpg::PeriodEstimate::carriers)
      .def_readonly("acf", &pcpg::PeriodEstimate::acf)
      .def_readonly("lag_step", &pcpg::PeriodEstimate::lag_step)
      .def_readonly("reason", &pcpg::PeriodEstimate::reason);

  m.def("estimate_period",
        [](const Eigen::Ref<const Eigen::VectorXd>& times, const Eigen::Ref<const RowMatrix>& values,
           const pcpg::PeriodOptions& options) {
          pcpg::SignalView s = view(times, values);
          py::gil_scoped_release release;
          return pcpg::estimate_period(s, options);
        },
        "times"_a, "values"_a, "options"_a = pcpg::PeriodOptions{});

  m.def("repeat_error",
        [](const Eigen::Ref<const RowMatrix>& values, int lag, const Eigen::Ref<const Eigen::VectorXd>& weight,
           const Eigen::Ref<const Eigen::VectorXd>& variance) {
          if (weight.size() != values.cols() || variance.size() != values.cols())
            throw py::value_error("weight and variance need one value per channel (" + std::to_string(values.cols()) + ")");
          return pcpg::repeat_error(values.data(), static_cast<int>(values.rows()), static_cast<int>(values.cols()), lag,
                                    weight.data(), variance.data());
        },
        "values"_a, "lag"_a, "weight"_a, "variance"_a);

  py::class_<pcpg::SpliceOptions>(m, "SpliceOptions", "How a loop is spliced (pcpg/metrics.hpp); the defaults are the core's")
      .def(py::init<>())
      .def_readwrite("range", &pcpg::SpliceOptions::range)
      .def_readwrite("prior_scale", &pcpg::SpliceOptions::prior_scale)
      .def_readwrite("seam_periods", &pcpg::SpliceOptions::seam_periods)
      .def_readwrite("short_share", &pcpg::SpliceOptions::short_share)
      .def_readwrite("coverage_power", &pcpg::SpliceOptions::coverage_power);

  py::class_<pcpg::LoopWindow>(m, "LoopWindow")
      .def_readonly("found", &pcpg::LoopWindow::found)
      .def_readonly("start", &pcpg::LoopWindow::start)
      .def_readonly("length", &pcpg::LoopWindow::length);

  m.def("splice_loop",
        [](const Eigen::Ref<const Eigen::VectorXd>& times, const Eigen::Ref<const RowMatrix>& values,
           const Eigen::VectorXd& mean, const Eigen::VectorXd& scale, double period, double rate,
           const pcpg::SpliceOptions& options) {
          pcpg::SignalView s = view(times, values);
          pcpg::Normalization norm;
          norm.mean = mean;
          norm.scale = scale;
          py::gil_scoped_release release;
          return pcpg::splice_loop(s, norm, period, rate, options);
        },
        "times"_a, "values"_a, "mean"_a, "scale"_a, "period"_a, "rate"_a, "options"_a = pcpg::SpliceOptions{});

  py::class_<pcpg::Pattern, std::shared_ptr<pcpg::Pattern>>(m, "Pattern")
      .def(py::init([](double fundamental, const std::vector<py::tuple>& channels, const std::string& provenance) {
             std::vector<pcpg::Channel> out;
             for (const py::tuple& t : channels) {
               if (t.size() != 3) throw py::value_error("each channel is (name, offset, components)");
               pcpg::Channel ch;
               ch.name = t[0].cast<std::string>();
               ch.offset = t[1].cast<double>();
               for (const py::handle& k : t[2]) {
                 auto c = k.cast<py::sequence>();
                 if (c.size() != 3) throw py::value_error("each component is (harmonic, amplitude, phase)");
                 const double h = c[0].cast<double>();
                 if (h != static_cast<double>(static_cast<int>(h)))
                   throw py::value_error("harmonic " + std::to_string(h) + " is not an integer");
                 ch.components.push_back({static_cast<int>(h), c[1].cast<double>(), c[2].cast<double>()});
               }
               out.push_back(std::move(ch));
             }
             return std::make_shared<pcpg::Pattern>(fundamental, std::move(out), provenance);
           }),
           "fundamental"_a, "channels"_a, "provenance"_a = "{}")
      .def_property_readonly("fundamental", &pcpg::Pattern::fundamental)
      .def_property_readonly("period", &pcpg::Pattern::period)
      .def_property_readonly("channels", &pcpg::Pattern::channels)
      .def_property_readonly("max_harmonic", &pcpg::Pattern::max_harmonic)
      .def_property_readonly("provenance", &pcpg::Pattern::provenance)
      .def("channel", [](const pcpg::Pattern& p, int c) {
        if (c < 0 || c >= p.channels()) throw py::index_error("no channel " + std::to_string(c));
        return components_array(p.channel(c));
      }, "index"_a)
      .def("evaluate", [](const pcpg::Pattern& p, const Eigen::Ref<const Eigen::VectorXd>& phase) {
        RowMatrix out(phase.size(), p.channels());
        for (Eigen::Index i = 0; i < phase.size(); ++i)
          for (int c = 0; c < p.channels(); ++c) out(i, c) = p.evaluate(c, phase[i]);
        return out;
      }, "phase"_a)
      .def("to_json", [](const pcpg::Pattern& p, int indent) { return pcpg::pattern_to_json(p, indent); },
           "indent"_a = 2)
      .def_static("from_json", [](const std::string& text) {
        std::shared_ptr<const pcpg::Pattern> out;
        std::string message;
        check(pcpg::pattern_from_json(text, &out, &message), "pattern", message);
        return std::const_pointer_cast<pcpg::Pattern>(out);
      }, "text"_a)
      .def("save", [](const pcpg::Pattern& p, const std::string& path) {
        std::string message;
        check(pcpg::save_pattern(p, path, &message), "save", message);
      }, "path"_a)
      .def_static("load", [](const std::string& path) {
        std::shared_ptr<const pcpg::Pattern> out;
        std::string message;
        const pcpg::Result r = pcpg::load_pattern(path, &out, &message);
        check(r, "load", message);
        return std::const_pointer_cast<pcpg::Pattern>(out);
      }, "path"_a);

  py::class_<pcpg::CycleFit>(m, "CycleFit")
      .def_readonly("error", &pcpg::CycleFit::error)
      .def_readonly("shift", &pcpg::CycleFit::shift)
      .def_readonly("channel_error", &pcpg::CycleFit::channel_error);

  m.def("cycle_error",
        [](const pcpg::Pattern& pattern, const Eigen::Ref<const Eigen::MatrixXd>& reference,
           const std::vector<int>& channels, const std::vector<double>& weight) {
          pcpg::CycleFit fit;
          std::string message;
          pcpg::Result r;
          {
            py::gil_scoped_release release;
            r = pcpg::cycle_error(pattern, reference, channels, weight, &fit, &message);
          }
          check(r, "cycle_error", message);
          return fit;
        },
        "pattern"_a, "reference"_a, "channels"_a, "weight"_a = std::vector<double>{});

  py::class_<pcpg::FidelityOptions>(m, "FidelityOptions",
                                    "How cycle_fidelity cuts and judges (pcpg/fidelity.hpp); the defaults are the core's")
      .def(py::init<>())
      .def_readwrite("bins", &pcpg::FidelityOptions::bins)
      .def_readwrite("steps_per_period", &pcpg::FidelityOptions::steps_per_period)
      .def_readwrite("min_cycle", &pcpg::FidelityOptions::min_cycle)
      .def_readwrite("max_cycle", &pcpg::FidelityOptions::max_cycle)
      .def_readwrite("max_cycles", &pcpg::FidelityOptions::max_cycles)
      .def_readwrite("variation_floor", &pcpg::FidelityOptions::variation_floor)
      .def_readwrite("still_amplitude", &pcpg::FidelityOptions::still_amplitude)
      .def_readwrite("min_periodicity", &pcpg::FidelityOptions::min_periodicity)
      .def_readwrite("lost_ratio", &pcpg::FidelityOptions::lost_ratio)
      .def_readwrite("overshoot_ratio", &pcpg::FidelityOptions::overshoot_ratio)
      .def_readwrite("invented_factor", &pcpg::FidelityOptions::invented_factor)
      .def_readwrite("max_ratio", &pcpg::FidelityOptions::max_ratio)
      .def_readwrite("ratio_cycles", &pcpg::FidelityOptions::ratio_cycles);

  py::class_<pcpg::CycleFidelity>(m, "CycleFidelity")
      .def_readonly("cycles", &pcpg::CycleFidelity::cycles)
      .def_readonly("boundaries", &pcpg::CycleFidelity::boundaries)
      .def_readonly("period", &pcpg::CycleFidelity::period)
      .def_readonly("drift", &pcpg::CycleFidelity::drift)
      .def_readonly("error", &pcpg::CycleFidelity::error)
      .def_readonly("variation", &pcpg::CycleFidelity::variation)
      .def_readonly("ratio", &pcpg::CycleFidelity::ratio)
      .def_readonly("cycle_errors", &pcpg::CycleFidelity::cycle_errors)
      .def_readonly("channel_error", &pcpg::CycleFidelity::channel_error)
      .def_readonly("channel_variation", &pcpg::CycleFidelity::channel_variation)
      .def_readonly("channel_rms", &pcpg::CycleFidelity::channel_rms)
      .def_readonly("person_amplitude", &pcpg::CycleFidelity::person_amplitude)
      .def_readonly("pattern_amplitude", &pcpg::CycleFidelity::pattern_amplitude)
      .def_readonly("amplitude_ratio", &pcpg::CycleFidelity::amplitude_ratio)
      .def_readonly("phase_lag", &pcpg::CycleFidelity::phase_lag)
      .def_readonly("periodicity", &pcpg::CycleFidelity::periodicity)
      .def_readonly("carriers", &pcpg::CycleFidelity::carriers)
      .def_readonly("lost", &pcpg::CycleFidelity::lost)
      .def_readonly("overshoot", &pcpg::CycleFidelity::overshoot)
      .def_readonly("invented", &pcpg::CycleFidelity::invented)
      .def_readonly("faithful", &pcpg::CycleFidelity::faithful)
      .def_readonly("person_cycle", &pcpg::CycleFidelity::person_cycle)
      .def_readonly("pattern_cycle", &pcpg::CycleFidelity::pattern_cycle);

  m.def("cycle_fidelity",
        [](const pcpg::Pattern& pattern, const Eigen::Ref<const Eigen::VectorXd>& times,
           const Eigen::Ref<const RowMatrix>& values, const pcpg::FidelityOptions& options) {
          pcpg::SignalView s = view(times, values);
          pcpg::CycleFidelity out;
          std::string message;
          pcpg::Result r;
          {
            py::gil_scoped_release release;
            r = pcpg::cycle_fidelity(pattern, s, options, &out, &message);
          }
          check(r, "cycle_fidelity", message);
          return out;
        },
        "pattern"_a, "times"_a, "values"_a, "options"_a = pcpg::FidelityOptions{});

  m.def("make_pattern",
        [](const pcpg::Learner& l, const std::vector<std::string>& names, const std::string& provenance,
           double min_amplitude) {
          return std::make_shared<pcpg::Pattern>(pcpg::make_pattern(l, names, provenance, min_amplitude));
        },
        "learner"_a, "names"_a, "provenance"_a = "{}", "min_amplitude"_a = 0.0);

  py::class_<pcpg::RslOptions>(m, "RslOptions")
      .def(py::init<>())
      .def_readwrite("band_low", &pcpg::RslOptions::band_low)
      .def_readwrite("band_high", &pcpg::RslOptions::band_high)
      .def_readwrite("harmonic_ceiling", &pcpg::RslOptions::harmonic_ceiling)
      .def_readwrite("initial_oscillators", &pcpg::RslOptions::initial_oscillators)
      .def_readwrite("max_oscillators", &pcpg::RslOptions::max_oscillators)
      .def_readwrite("max_rounds", &pcpg::RslOptions::max_rounds)
      .def_readwrite("tolerance", &pcpg::RslOptions::tolerance)
      .def_readwrite("first_round_time", &pcpg::RslOptions::first_round_time)
      .def_readwrite("round_periods", &pcpg::RslOptions::round_periods)
      .def_readwrite("min_round_time", &pcpg::RslOptions::min_round_time)
      .def_readwrite("max_round_time", &pcpg::RslOptions::max_round_time)
      .def_readwrite("first_round_epsilon", &pcpg::RslOptions::first_round_epsilon)
      .def_readwrite("phase_coupling", &pcpg::RslOptions::phase_coupling)
      .def_readwrite("dt", &pcpg::RslOptions::dt)
      .def_readwrite("integrator", &pcpg::RslOptions::integrator)
      .def_readwrite("rk4_above_phase_step", &pcpg::RslOptions::rk4_above_phase_step)
      .def_readwrite("gains", &pcpg::RslOptions::gains)
      .def_readwrite("prune_amplitude", &pcpg::RslOptions::prune_amplitude)
      .def_readwrite("merge_tolerance", &pcpg::RslOptions::merge_tolerance)
      .def_readwrite("integer_tolerance", &pcpg::RslOptions::integer_tolerance)
      .def_readwrite("residual_threshold", &pcpg::RslOptions::residual_threshold)
      .def_readwrite("min_periodicity", &pcpg::RslOptions::min_periodicity)
      .def_readwrite("min_strength", &pcpg::RslOptions::min_strength)
      .def_readwrite("min_share", &pcpg::RslOptions::min_share)
      .def_readwrite("loop_snap", &pcpg::RslOptions::loop_snap)
      .def_readwrite("min_read_time", &pcpg::RslOptions::min_read_time)
      .def_readwrite("reference_channel", &pcpg::RslOptions::reference_channel)
      .def_readwrite("seed", &pcpg::RslOptions::seed)
      .def_readwrite("record_interval", &pcpg::RslOptions::record_interval);

  py::enum_<pcpg::StopReason>(m, "StopReason")
      .value("CONTINUE", pcpg::StopReason::Continue)
      .value("CONVERGED", pcpg::StopReason::Converged)
      .value("NO_IMPROVEMENT", pcpg::StopReason::NoImprovement)
      .value("ROUND_BUDGET", pcpg::StopReason::RoundBudget)
      .value("FUNDAMENTAL_LOST", pcpg::StopReason::FundamentalLost)
      .value("NO_FUNDAMENTAL", pcpg::StopReason::NoFundamental)
      .value("TOO_SHORT", pcpg::StopReason::TooShort)
      .def_property_readonly("key", [](pcpg::StopReason r) { return std::string(pcpg::to_string(r)); });

  py::class_<pcpg::RslRound>(m, "RslRound")
      .def_readonly("index", &pcpg::RslRound::index)
      .def_readonly("start_time", &pcpg::RslRound::start_time)
      .def_readonly("duration", &pcpg::RslRound::duration)
      .def_readonly("loop_start", &pcpg::RslRound::loop_start)
      .def_readonly("loop_length", &pcpg::RslRound::loop_length)
      .def_readonly("epsilon", &pcpg::RslRound::epsilon)
      .def_readonly("frequency_held", &pcpg::RslRound::frequency_held)
      .def_readonly("integrator", &pcpg::RslRound::integrator)
      .def_readonly("reference_channel", &pcpg::RslRound::reference_channel)
      .def_readonly("start_frequencies", &pcpg::RslRound::start_frequencies)
      .def_readonly("frequencies", &pcpg::RslRound::frequencies)
      .def_readonly("amplitudes", &pcpg::RslRound::amplitudes)
      .def_readonly("harmonics", &pcpg::RslRound::harmonics)
      .def_readonly("fundamental", &pcpg::RslRound::fundamental)
      .def_readonly("error", &pcpg::RslRound::error)
      .def_readonly("channel_error", &pcpg::RslRound::channel_error)
      .def_readonly("loop_error", &pcpg::RslRound::loop_error)
      .def_readonly("tempo_deviation", &pcpg::RslRound::tempo_deviation)
      .def_readonly("tempo_warped", &pcpg::RslRound::tempo_warped)
      .def_readonly("stop", &pcpg::RslRound::stop)
      .def_readonly("decision", &pcpg::RslRound::decision)
      .def_readonly("history", &pcpg::RslRound::history)
      .def_readonly("history_channel", &pcpg::RslRound::history_channel);

  // What learn_rsl returns: the result code and message of the core beside its RslResult.
  py::class_<RslOutcome>(m, "RslOutcome")
      .def_readonly("status", &RslOutcome::status)
      .def_readonly("message", &RslOutcome::message)
      .def_property_readonly("pattern", [](const RslOutcome& o) -> py::object {
        if (!pcpg::ok(o.status) || !o.result.pattern) return py::none();
        return py::cast(std::const_pointer_cast<pcpg::Pattern>(o.result.pattern));
      })
      .def_property_readonly("rounds", [](const RslOutcome& o) { return o.result.rounds; })
      .def_property_readonly("best_round", [](const RslOutcome& o) { return o.result.best_round; })
      .def_property_readonly("simulated_time", [](const RslOutcome& o) { return o.result.simulated_time; })
      .def_property_readonly("periodicity", [](const RslOutcome& o) { return o.result.periodicity; })
      .def_property_readonly("estimate", [](const RslOutcome& o) { return o.result.estimate; });

  m.def("learn_rsl",
        [](const Eigen::Ref<const Eigen::VectorXd>& times, const Eigen::Ref<const RowMatrix>& values,
           const std::vector<std::string>& names, const pcpg::RslOptions& options,
           const std::function<bool(int, double, double, double)>& progress, const std::string& provenance) {
          pcpg::SignalView s = view(times, values);
          RslOutcome out;
          {
            py::gil_scoped_release release;
            pcpg::RslProgress callback;
            if (progress)
              callback = [&progress](int round, double done, double total, double overall) {
                py::gil_scoped_acquire acquire;
                return progress(round, done, total, overall);
              };
            out.status = pcpg::learn_rsl(s, names, options, &out.result, callback, &out.message, provenance);
          }
          return out;
        },
        "times"_a, "values"_a, "names"_a, "options"_a, "progress"_a = nullptr, "provenance"_a = "{}");

  py::class_<pcpg::PatternGenerator>(m, "PatternGenerator")
      .def(py::init([](std::shared_ptr<pcpg::Pattern> p, double dt, double gamma, double frequency_response,
                       double amplitude_response) {
             return pcpg::PatternGenerator(p, dt, pcpg::GeneratorOptions{gamma, frequency_response, amplitude_response});
           }),
           "pattern"_a, "dt"_a = 1e-3, "gamma"_a = pcpg::GeneratorOptions{}.gamma,
           "frequency_response"_a = pcpg::GeneratorOptions{}.frequency_response,
           "amplitude_response"_a = pcpg::GeneratorOptions{}.amplitude_response)
      .def("load", [](pcpg::PatternGenerator& g, std::shared_ptr<pcpg::Pattern> p) { check(g.load(p), "load"); },
           "pattern"_a)
      .def("reset", [](pcpg::PatternGenerator& g, double phase, double radius) {
        check(g.reset(phase, radius), "reset");
      }, "phase"_a = 0.0, "radius"_a = 1.0)
      .def("set_frequency_scale", [](pcpg::PatternGenerator& g, double s) {
        check(g.set_frequency_scale(s), "set_frequency_scale",
              "scale must be finite, >= 0 and slow enough that the highest harmonic turns at most "
              "PatternGenerator::kMaxPhaseStep (1 rad) per dt");
      }, "scale"_a)
      .def("set_amplitude_scale", [](pcpg::PatternGenerator& g, double s) {
        check(g.set_amplitude_scale(s), "set_amplitude_scale", "scale must be finite, >= 0 and <= 1e6");
      }, "scale"_a)
      .def("set_channel_amplitude_scale", [](pcpg::PatternGenerator& g, int c, double s) {
        check(g.set_amplitude_scale(c, s), "set_amplitude_scale", "channel must exist and scale be finite, >= 0 and <= 1e6");
      }, "channel"_a, "scale"_a)
      .def("set_offset", [](pcpg::PatternGenerator& g, int c, double o) {
        check(g.set_offset(c, o), "set_offset", "channel must exist and offset be finite with |offset| <= 1e6");
      }, "channel"_a, "offset"_a)
      .def("perturb", [](pcpg::PatternGenerator& g, double dphase, double dradius) {
        check(g.perturb(dphase, dradius), "perturb");
      }, "phase"_a = 0.0, "radius"_a = 0.0)
      .def("step", [](pcpg::PatternGenerator& g) { check(g.step(), "step"); })
      .def("run", [](pcpg::PatternGenerator& g, long n) {
        if (n < 0) throw py::value_error("n_steps must be >= 0");
        const int c = g.channels();
        RowMatrix q(n, c), qd(n, c), qdd(n, c);
        Eigen::VectorXd t(n), phase(n);
        {
          py::gil_scoped_release release;
          for (long k = 0; k < n; ++k) {
            g.step();
            q.row(k) = g.position().transpose();
            qd.row(k) = g.velocity().transpose();
            qdd.row(k) = g.acceleration().transpose();
            t[k] = g.time();
            phase[k] = g.phase();
          }
        }
        return py::make_tuple(t, q, qd, qdd, phase);
      }, "n_steps"_a)
      .def_property_readonly("position", [](const pcpg::PatternGenerator& g) { return Eigen::VectorXd(g.position()); })
      .def_property_readonly("velocity", [](const pcpg::PatternGenerator& g) { return Eigen::VectorXd(g.velocity()); })
      .def_property_readonly("acceleration",
                             [](const pcpg::PatternGenerator& g) { return Eigen::VectorXd(g.acceleration()); })
      .def_property_readonly("phase", &pcpg::PatternGenerator::phase)
      .def_property_readonly("radius", &pcpg::PatternGenerator::radius)
      .def_property_readonly("frequency", &pcpg::PatternGenerator::frequency)
      .def_property_readonly("time", &pcpg::PatternGenerator::time)
      .def_property_readonly("dt", &pcpg::PatternGenerator::dt)
      .def_property_readonly("channels", &pcpg::PatternGenerator::channels);
  m.attr("PatternGenerator").attr("MAX_AMPLITUDE_SCALE") = pcpg::PatternGenerator::kMaxAmplitudeScale;
  m.attr("PatternGenerator").attr("MAX_OFFSET") = pcpg::PatternGenerator::kMaxOffset;
  m.attr("PatternGenerator").attr("MAX_PHASE_STEP") = pcpg::PatternGenerator::kMaxPhaseStep;

  void bind_afs(py::module_ & m);  // bindings/afs.cpp
  bind_afs(m);
}
