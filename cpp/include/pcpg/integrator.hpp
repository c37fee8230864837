// The integration schemes of the learners (pcpg/learner.hpp, pcpg/afs.hpp): a header of its own,
// so that options structs name a scheme without depending on a learner.
#pragma once

#include <cstdint>

namespace pcpg {

/// Euler: one evaluation per step. RK4: four, and a phase error of (w dt)^5 instead of (w dt)^2.
enum class Integrator : std::uint8_t { Euler, RK4 };

}  // namespace pcpg
