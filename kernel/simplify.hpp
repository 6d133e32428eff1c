// Fewer rows of a timed polyline within a tolerance at every instant (Douglas–Peucker in time).
//
// A fleet's robot becomes a moving disc for the robots planned after it; its plan bends along the
// circumscribed arcs of the exact envelopes in many short steps, and every step is a piece the
// timing layer cuts. The disc follows the kept rows, grown by the tolerance. Here, not in Python:
// the paper's 10-robot fleet spent about a millisecond (6 %) in this loop as Python floats.
#pragma once

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <utility>
#include <vector>

namespace detour {

// Which of the n rows (x, y, t; times strictly increasing) to keep, into keep[0, n): the first
// and the last, and recursively the first row of the largest deviation from the chord between two
// kept rows while that deviation exceeds `tol` (every row with two or fewer, or no tolerance). A row's deviation is measured against where the chord is *at its
// time*, so the kept rows stay within `tol` of the polyline at every instant: the difference of
// two motions linear between the union of their times is largest at one of those times.
inline void simplify_timed(const double* rows, size_t n, double tol, bool* keep) {
    bool all = n <= 2 || !(tol > 0);
    std::fill(keep, keep + n, all);
    if (all) return;
    keep[0] = keep[n - 1] = true;
    auto x = [&](size_t k) { return rows[3 * k]; };
    auto y = [&](size_t k) { return rows[3 * k + 1]; };
    auto t = [&](size_t k) { return rows[3 * k + 2]; };
    std::vector<std::pair<size_t, size_t>> stack{{0, n - 1}};
    while (!stack.empty()) {
        auto [i, j] = stack.back();
        stack.pop_back();
        if (j - i < 2) continue;
        double ax = x(i), ay = y(i), at = t(i);
        double dx = x(j) - ax, dy = y(j) - ay, dt = t(j) - at;
        double worst = -1.0;
        size_t m = i;
        for (size_t k = i + 1; k < j; ++k) {
            double f = (t(k) - at) / dt;
            double dev = std::hypot(x(k) - (ax + f * dx), y(k) - (ay + f * dy));
            if (dev > worst) worst = dev, m = k;
        }
        if (worst > tol) {
            keep[m] = true;
            stack.push_back({i, m});
            stack.push_back({m, j});
        }
    }
}

}  // namespace detour
