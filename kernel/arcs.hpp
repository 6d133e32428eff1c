// Arcs on the wire: a plan is a polyline, so an arc the path wraps is emitted as the polyline
// that circumscribes it, which lies outside the circle (the robot keeps at least its clearance
// from the corner or circle it wraps) and is longer than the arc by the factor tan(h) / h for
// steps of 2 h radians.
#pragma once

#include <cmath>
#include <vector>

#include "geometry.hpp"

namespace detour {

// Largest step of a circumscribed arc, radians: tan(h) / h - 1 < 1e-4 for h = kArcStep / 2, so an
// emitted path is at most 1e-4 (relative) longer than the true shortest path.
constexpr double kArcStep = 0.0346;

// Appends the circumscribed polyline of `arc` with steps of at most `step` radians: its first and
// last points are the arc's ends (on the circle), the others lie at r / cos(half a step), and
// every piece is tangent to the circle.
inline void circumscribe(const Arc& arc, double step, std::vector<V2>& out) {
    out.push_back(arc.start());
    if (arc.sweep <= 0 || arc.r <= 0) return;
    int k = std::max(1, static_cast<int>(std::ceil(arc.sweep / step - 1e-12)));
    double delta = arc.sweep / k;
    double far = arc.r / std::cos(0.5 * delta);
    Arc outer{arc.c, far, arc.from, arc.sweep, arc.sigma};
    for (int j = 0; j < k; ++j) out.push_back(outer.at((j + 0.5) * delta));
    out.push_back(arc.end());
}

}  // namespace detour
