// Internal to the core: golden-section search for the minimum of a function on an interval.
#pragma once

#include <cmath>

namespace pcpg::detail {

/// Minimises f, unimodal on [lo, hi], until the bracket is narrower than tol; returns the
/// middle of the final bracket.
template <class F>
double golden_section_min(F&& f, double lo, double hi, double tol) {
  const double g = 0.5 * (std::sqrt(5.0) - 1.0);
  double m1 = hi - g * (hi - lo), m2 = lo + g * (hi - lo);
  double f1 = f(m1), f2 = f(m2);
  while (hi - lo > tol) {
    if (f1 < f2) {
      hi = m2;
      m2 = m1;
      f2 = f1;
      m1 = hi - g * (hi - lo);
      f1 = f(m1);
    } else {
      lo = m1;
      m1 = m2;
      f1 = f2;
      m2 = lo + g * (hi - lo);
      f2 = f(m2);
    }
  }
  return 0.5 * (lo + hi);
}

}  // namespace pcpg::detail
