// Umbrella header of the pcpg core.
#pragma once

#include "pcpg/batch.hpp"
#include "pcpg/integrator.hpp"
#include "pcpg/learner.hpp"
#include "pcpg/math.hpp"
#include "pcpg/metrics.hpp"
#include "pcpg/pattern.hpp"
#include "pcpg/pattern_generator.hpp"
#include "pcpg/pattern_io.hpp"
#include "pcpg/result.hpp"
#include "pcpg/rsl.hpp"
