// Plane geometry of the kernel: vectors, distances between points, segments and circular arcs,
// and the tangent segments between two circles.
//
// Everything is double precision in coordinates relative to the map's origin (the Python facade
// translates the scene so that its centre is at 0: a scene far from the origin keeps the precision
// of a small one). No tolerance lives here: callers compare against their own thresholds.
#pragma once

#include <algorithm>
#include <cmath>

namespace detour {

struct V2 {
    double x = 0.0, y = 0.0;
};

inline V2 operator+(V2 a, V2 b) { return {a.x + b.x, a.y + b.y}; }
inline V2 operator-(V2 a, V2 b) { return {a.x - b.x, a.y - b.y}; }
inline V2 operator*(double k, V2 a) { return {k * a.x, k * a.y}; }
inline double dot(V2 a, V2 b) { return a.x * b.x + a.y * b.y; }
inline double cross(V2 a, V2 b) { return a.x * b.y - a.y * b.x; }
inline double norm(V2 a) { return std::sqrt(a.x * a.x + a.y * a.y); }  // not hypot: 5x faster
inline V2 left(V2 a) { return {-a.y, a.x}; }  // a turned by +90 degrees
inline V2 unit(V2 a) {
    double n = norm(a);
    // A vector below about 1e-154 has a square that underflows to 0 (a polygon edge 1e-200 long,
    // say): hypot does not, and such a vector still has a direction.
    if (!(n > 0) && (a.x != 0 || a.y != 0)) n = std::hypot(a.x, a.y);
    return n > 0 ? V2{a.x / n, a.y / n} : V2{0.0, 0.0};
}

constexpr double kTwoPi = 6.283185307179586476925286766559;

// Distance from p to segment a b.
inline double point_segment_distance(V2 p, V2 a, V2 b) {
    V2 ab = b - a;
    double len2 = dot(ab, ab);
    double t = len2 > 0 ? std::clamp(dot(p - a, ab) / len2, 0.0, 1.0) : 0.0;
    return norm(p - (a + t * ab));
}

// Squared distance from p to segment a b.
inline double point_segment_distance2(V2 p, V2 a, V2 b) {
    V2 ab = b - a;
    double len2 = dot(ab, ab);
    double t = len2 > 0 ? std::clamp(dot(p - a, ab) / len2, 0.0, 1.0) : 0.0;
    V2 q = p - (a + t * ab);
    return dot(q, q);
}

// Parameter of the point of segment a b closest to p, in [0, 1].
inline double closest_parameter(V2 p, V2 a, V2 b) {
    V2 ab = b - a;
    double len2 = dot(ab, ab);
    return len2 > 0 ? std::clamp(dot(p - a, ab) / len2, 0.0, 1.0) : 0.0;
}

// Do the closed segments p0 p1 and q0 q1 cross or touch (exact orientation signs)?
inline bool segments_intersect(V2 p0, V2 p1, V2 q0, V2 q1) {
    double d1 = cross(p1 - p0, q0 - p0), d2 = cross(p1 - p0, q1 - p0);
    double d3 = cross(q1 - q0, p0 - q0), d4 = cross(q1 - q0, p1 - q0);
    if (((d1 > 0 && d2 < 0) || (d1 < 0 && d2 > 0)) && ((d3 > 0 && d4 < 0) || (d3 < 0 && d4 > 0)))
        return true;
    auto on = [](V2 a, V2 b, V2 c, double d) {  // c on segment a b, given cross = d
        return d == 0 && std::min(a.x, b.x) <= c.x && c.x <= std::max(a.x, b.x) &&
               std::min(a.y, b.y) <= c.y && c.y <= std::max(a.y, b.y);
    };
    return on(p0, p1, q0, d1) || on(p0, p1, q1, d2) || on(q0, q1, p0, d3) || on(q0, q1, p1, d4);
}

inline double segment_segment_distance(V2 p0, V2 p1, V2 q0, V2 q1) {
    if (segments_intersect(p0, p1, q0, q1)) return 0.0;
    return std::min(std::min(point_segment_distance(p0, q0, q1), point_segment_distance(p1, q0, q1)),
                    std::min(point_segment_distance(q0, p0, p1), point_segment_distance(q1, p0, p1)));
}

// Is the distance between segments p0 p1 and q0 q1 below thr (> 0)?
inline bool segments_closer_than(V2 p0, V2 p1, V2 q0, V2 q1, double thr) {
    if (std::max(p0.x, p1.x) + thr <= std::min(q0.x, q1.x) || std::max(q0.x, q1.x) + thr <= std::min(p0.x, p1.x) ||
        std::max(p0.y, p1.y) + thr <= std::min(q0.y, q1.y) || std::max(q0.y, q1.y) + thr <= std::min(p0.y, p1.y))
        return false;
    double t2 = thr * thr;
    if (point_segment_distance2(p0, q0, q1) < t2 || point_segment_distance2(p1, q0, q1) < t2 ||
        point_segment_distance2(q0, p0, p1) < t2 || point_segment_distance2(q1, p0, p1) < t2)
        return true;
    return segments_intersect(p0, p1, q0, q1);
}

// A circular arc: centre c, radius r, from the unit radial direction `from`, sweeping `sweep`
// radians (0 <= sweep < 2 pi) counter-clockwise if sigma > 0, clockwise if sigma < 0.
struct Arc {
    V2 c;
    double r;
    V2 from;
    double sweep;
    int sigma;

    // Angle from `from` to unit direction u, measured the way the arc turns, in [0, 2 pi).
    double angle_to(V2 u) const {
        double a = std::atan2(sigma * cross(from, u), dot(from, u));
        return a < 0 ? a + kTwoPi : a;
    }
    bool covers(V2 u) const { return angle_to(u) <= sweep; }
    V2 at(double angle) const {
        double ca = std::cos(angle), sa = std::sin(angle) * sigma;
        V2 d{from.x * ca - from.y * sa, from.x * sa + from.y * ca};
        return c + r * d;
    }
    V2 end() const { return at(sweep); }
    V2 start() const { return c + r * from; }

    // Distance from point p to the arc.
    double distance(V2 p) const {
        V2 d = p - c;
        double n = norm(d);
        if (n > 0 && covers(V2{d.x / n, d.y / n})) return std::fabs(n - r);
        if (n == 0) return r;
        return std::min(norm(p - start()), norm(p - end()));
    }

    // Distance from segment a b to the arc: the closest pair is an end of one of them against the
    // other, the common normal through the centre, or a crossing (distance 0).
    double distance(V2 a, V2 b) const {
        double best = std::min(distance(a), distance(b));
        best = std::min(best, std::min(point_segment_distance(start(), a, b),
                                       point_segment_distance(end(), a, b)));
        V2 ab = b - a;
        double len2 = dot(ab, ab);
        if (len2 > 0) {
            double t = std::clamp(dot(c - a, ab) / len2, 0.0, 1.0);
            V2 foot = a + t * ab;
            best = std::min(best, distance(foot));
            // Crossings of the segment's line with the circle.
            V2 f = a - c;
            double B = dot(f, ab), C = dot(f, f) - r * r;
            double disc = B * B - len2 * C;
            if (disc >= 0) {
                double sq = std::sqrt(disc);
                for (double s : {(-B - sq) / len2, (-B + sq) / len2}) {
                    if (s < 0 || s > 1) continue;
                    V2 q = a + s * ab - c;
                    double n = norm(q);
                    if (n > 0 && covers(V2{q.x / n, q.y / n})) return 0.0;
                }
            }
        }
        return best;
    }

    // Axis-aligned bounds.
    void bounds(double& x0, double& y0, double& x1, double& y1) const {
        V2 s = start(), e = end();
        x0 = std::min(s.x, e.x), x1 = std::max(s.x, e.x);
        y0 = std::min(s.y, e.y), y1 = std::max(s.y, e.y);
        const V2 axes[4] = {{1, 0}, {0, 1}, {-1, 0}, {0, -1}};
        for (V2 u : axes) {
            if (!covers(u)) continue;
            V2 q = c + r * u;
            x0 = std::min(x0, q.x), x1 = std::max(x1, q.x);
            y0 = std::min(y0, q.y), y1 = std::max(y1, q.y);
        }
    }
};

// The segment tangent to two circles, leaving circle 1 (centre c1) and reaching circle 2, where a
// path wrapping a circle counter-clockwise has the centre on its left. k = sigma * radius (sigma
// +1: counter-clockwise, -1: clockwise, 0 for a point). Gives the unit direction d, the tangent
// points p1, p2 and the length; false when the circles overlap too much for such a tangent.
inline bool tangent(V2 c1, double k1, V2 c2, double k2, V2& d, V2& p1, V2& p2, double& length) {
    V2 D = c2 - c1;
    double l2 = dot(D, D);
    double q = k2 - k1;
    double lam2 = l2 - q * q;
    if (!(lam2 > 0)) return false;
    double lam = std::sqrt(lam2);
    V2 LD = left(D);
    d = (1.0 / l2) * (lam * D - q * LD);
    V2 Ld = left(d);
    p1 = c1 - k1 * Ld;
    p2 = c2 - k2 * Ld;
    length = lam;
    return true;
}

}  // namespace detour
