// Moving obstacles' envelopes and the regions they forbid on a leg (see moving.hpp).
#include "moving.hpp"

#include <algorithm>

namespace detour {

namespace {

// Slower than this (m/s) is standing still (see the Movers constructor).
constexpr double kStill = 1e-15;

// Regions never reach beyond this time: a moving obstacle's window on a bounded leg is finite, so
// this only guards the arithmetic against an overflowed bound.
constexpr double kTimeCap = 1e12;

// Obstacles crossing the leg slower than this (m/s, relative to their speed) are treated as moving
// along it: the affine map (s, t) -> x is too ill-conditioned to invert.
constexpr double kParallel = 1e-6;

// Roots of |A + lambda B|^2 = r^2, lo <= hi; false when the line misses the circle.
bool line_circle(V2 A, V2 B, double r, double& lo, double& hi) {
    double bb = dot(B, B);
    if (!(bb > 0)) {  // B is (numerically) zero: the whole line or none of it
        if (!(dot(A, A) < r * r)) return false;
        lo = -kInf, hi = kInf;
        return true;
    }
    double ab = dot(A, B);
    double disc = ab * ab - bb * (dot(A, A) - r * r);
    if (!(disc > 0)) return false;
    double sq = std::sqrt(disc);
    // Stable form: the root of larger magnitude first, the other from the product of roots.
    double q = ab >= 0 ? -(ab + sq) : -(ab - sq);
    double r1 = q / bb;
    double r2 = q != 0 ? (dot(A, A) - r * r) / q : -r1;
    lo = std::min(r1, r2), hi = std::max(r1, r2);
    return true;
}

// Extremes of alpha s + beta t over the closure of an ellipse region clipped to s0 <= s <= s1.
bool ellipse_extremes(const Region& r, double s0, double s1, double alpha, double beta, double& lo,
                      double& hi) {
    double S0 = std::max(0.0, s0), S1 = std::min(r.length, s1);
    double T = std::min(r.t_hi, kTimeCap) - r.t_lo;
    if (!(S1 >= S0) || !(T >= 0)) return false;
    lo = kInf, hi = -kInf;
    auto take = [&](double s, double tp) {
        double v = alpha * s + beta * (r.t_lo + tp);
        lo = std::min(lo, v), hi = std::max(hi, v);
    };
    // Tangent points: x = q0 + M (s, t') with M = [u | -w]; the linear function is c . (x - q0)
    // plus a constant, extreme on the circle |x| = r at x = -+ r c / |c|.
    double det = -cross(r.u, r.w);
    V2 c{(alpha * -r.w.y + beta * -r.u.y) / det, (alpha * r.w.x + beta * r.u.x) / det};
    double cn = norm(c);
    if (cn > 0) {
        for (double sign : {-1.0, 1.0}) {
            V2 x = (sign * r.r / cn) * c;
            V2 d = x - r.q0;
            double s = (-r.w.y * d.x + r.w.x * d.y) / det;
            double tp = (-r.u.y * d.x + r.u.x * d.y) / det;
            if (s >= S0 && s <= S1 && tp >= 0 && tp <= T) take(s, tp);
        }
    }
    // The box's sides inside the ellipse.
    double a, b;
    for (double tp : {0.0, T}) {  // t fixed: s = lambda
        V2 A = r.q0 - tp * r.w;
        if (line_circle(A, r.u, r.r, a, b)) {
            a = std::max(a, S0), b = std::min(b, S1);
            if (a <= b) take(a, tp), take(b, tp);
        }
    }
    for (double s : {S0, S1}) {  // s fixed: t' = lambda
        V2 A = r.q0 + s * r.u;
        if (line_circle(A, -1.0 * r.w, r.r, a, b)) {
            a = std::max(a, 0.0), b = std::min(b, T);
            if (a <= b) take(s, a), take(s, b);
        }
    }
    return lo <= hi;
}

}  // namespace

void clip_convex(std::vector<V2>& poly, V2 n, double c, std::vector<V2>& out) {
    out.clear();
    size_t m = poly.size();
    if (m == 0) return;
    // A component far below the other is zero: regions may reach large t, where it would only
    // add rounding.
    double big = std::max(std::fabs(n.x), std::fabs(n.y));
    if (std::fabs(n.x) < 1e-15 * big) n.x = 0;
    if (std::fabs(n.y) < 1e-15 * big) n.y = 0;
    auto value = [&](V2 p) { return (n.x != 0 ? n.x * p.x : 0.0) + (n.y != 0 ? n.y * p.y : 0.0) - c; };
    for (size_t i = 0; i < m; ++i) {
        V2 cur = poly[i], nxt = poly[(i + 1) % m];
        double vc = value(cur), vn = value(nxt);
        if (vc <= 0) out.push_back(cur);
        if ((vc < 0 && vn > 0) || (vn < 0 && vc > 0)) {
            double f = vc / (vc - vn);
            out.push_back(cur + f * (nxt - cur));
        }
    }
    poly.swap(out);
}

void LegRegions::add_polygon(Region r, const std::vector<V2>& poly) {
    r.kind = Region::poly;
    r.begin = static_cast<int32_t>(pool.size());
    pool.insert(pool.end(), poly.begin(), poly.end());
    r.end = static_cast<int32_t>(pool.size());
    r.s_lo = kInf, r.s_hi = -kInf;
    for (V2 q : poly) r.s_lo = std::min(r.s_lo, q.x), r.s_hi = std::max(r.s_hi, q.x);
    regions.push_back(r);
}

double LegRegions::s_min(const Region& r) const { return r.s_lo; }

bool LegRegions::standing(const Region& r, double s, double& lo, double& hi) const {
    if (r.kind == Region::band) {
        if (!(r.s_lo < s && s < r.s_hi)) return false;
        lo = r.t_lo, hi = r.t_hi;
        return true;
    }
    if (r.kind == Region::ellipse) {
        if (!(0 < s && s < r.length)) return false;
        double a, b;
        if (!line_circle(r.q0 + s * r.u, -1.0 * r.w, r.r, a, b)) return false;
        double T = std::min(r.t_hi, kTimeCap) - r.t_lo;
        lo = r.t_lo + std::max(a, 0.0), hi = r.t_lo + std::min(b, T);
        return hi > lo;
    }
    if (!(r.s_lo < s && s < r.s_hi)) return false;
    lo = kInf, hi = -kInf;
    int32_t m = r.end - r.begin;
    for (int32_t k = 0; k < m; ++k) {
        V2 p = pool[r.begin + k], q = pool[r.begin + (k + 1) % m];
        double ds = q.x - p.x;
        if (ds == 0 || std::min(p.x, q.x) > s || std::max(p.x, q.x) < s) continue;
        double t = p.y + (s - p.x) / ds * (q.y - p.y);
        lo = std::min(lo, t), hi = std::max(hi, t);
    }
    return hi > lo;
}

bool LegRegions::departures(const Region& r, double s0, double s1, double speed, double& lo, double& hi) const {
    if (r.s_hi <= s0 || r.s_lo >= s1) return false;  // the hop ends before the region or starts after it
    if (r.kind == Region::band) {
        double a = std::max(r.s_lo, s0), b = std::min(r.s_hi, s1);
        if (!(b > a)) return false;
        lo = r.t_lo - (b - s0) / speed, hi = r.t_hi - (a - s0) / speed;
        return hi > lo;
    }
    if (r.kind == Region::ellipse) {
        if (!ellipse_extremes(r, s0, s1, -1.0 / speed, 1.0, lo, hi)) return false;
        lo += s0 / speed, hi += s0 / speed;
        return hi > lo;
    }
    // t - (s - s0) / speed over the polygon clipped to s0 <= s <= s1: the two clips of
    // clip_convex (s >= s0, then s <= s1) streamed vertex by vertex into the extremes, with the
    // same arithmetic, so the same points and extremes without copying the polygon twice (this
    // runs for every region on every hop of every chain).
    lo = kInf, hi = -kInf;
    int32_t kept = 0;
    auto sink = [&](V2 q) {
        double tau = q.y - (q.x - s0) / speed;
        lo = std::min(lo, tau), hi = std::max(hi, tau);
        ++kept;
    };
    // One clip against n.x * s <= c (n.x = +-1), as a stage of a pipeline: vertices in, clipped
    // vertices out to `next`, the closing edge on finish().
    auto stage = [](double nx, double c, auto& next) {
        struct Stage {
            double nx, c;
            decltype(next)& out;
            bool any = false;
            V2 first{}, prev{};
            double vfirst = 0, vprev = 0;
            double value(V2 q) const { return (nx * q.x + 0.0) - c; }  // clip_convex's value()
            void edge(V2 cur, double vc, V2 nxt, double vn) {
                if (vc <= 0) out(cur);
                if ((vc < 0 && vn > 0) || (vn < 0 && vc > 0)) {
                    double f = vc / (vc - vn);
                    out(cur + f * (nxt - cur));
                }
            }
            void operator()(V2 q) {
                double v = value(q);
                if (!any) first = q, vfirst = v, any = true;
                else edge(prev, vprev, q, v);
                prev = q, vprev = v;
            }
            void finish() {
                if (any) edge(prev, vprev, first, vfirst);
            }
        };
        return Stage{nx, c, next};
    };
    auto upper = stage(1.0, s1, sink);
    auto lower_then_upper = stage(-1.0, -s0, upper);
    auto lower = stage(-1.0, -s0, sink);
    bool clip_lo = r.s_lo < s0, clip_hi = r.s_hi > s1;  // as clip_convex is called
    for (int32_t k = r.begin; k < r.end; ++k) {
        V2 q = pool[k];
        if (clip_lo && clip_hi) lower_then_upper(q);
        else if (clip_lo) lower(q);
        else if (clip_hi) upper(q);
        else sink(q);
    }
    if (clip_lo && clip_hi) lower_then_upper.finish(), upper.finish();
    else if (clip_lo) lower.finish();
    else if (clip_hi) upper.finish();
    return kept >= 3 && hi > lo;  // the clipped polygon has three vertices or more
}

bool LegRegions::time_span(const Region& r, double& lo, double& hi) const {
    if (r.kind == Region::band) {
        lo = r.t_lo, hi = r.t_hi;
        return true;
    }
    if (r.kind == Region::ellipse) return ellipse_extremes(r, 0.0, r.length, 0.0, 1.0, lo, hi);
    lo = kInf, hi = -kInf;
    for (int32_t k = r.begin; k < r.end; ++k) lo = std::min(lo, pool[k].y), hi = std::max(hi, pool[k].y);
    return lo <= hi;
}

namespace {

// Triangles (vertex index triples, counter-clockwise) of a simple CCW polygon by ear clipping;
// vertices on a straight line are dropped. Falls back to the convex hull of what is left when
// rounding leaves no ear (a superset: safe).
std::vector<std::vector<V2>> convex_pieces(const std::vector<V2>& v) {
    size_t n = v.size();
    auto turn = [&](V2 a, V2 b, V2 c) { return cross(b - a, c - b); };
    bool convex = true;
    for (size_t k = 0; k < n && convex; ++k) convex = turn(v[(k + n - 1) % n], v[k], v[(k + 1) % n]) >= 0;
    if (convex) return {v};
    std::vector<std::vector<V2>> out;
    std::vector<size_t> idx(n);
    for (size_t k = 0; k < n; ++k) idx[k] = k;
    auto inside = [&](V2 p, V2 a, V2 b, V2 c) {  // in the closed triangle a b c (CCW)
        return cross(b - a, p - a) >= 0 && cross(c - b, p - b) >= 0 && cross(a - c, p - c) >= 0;
    };
    while (idx.size() > 3) {
        size_t m = idx.size();
        bool clipped = false;
        for (size_t i = 0; i < m; ++i) {
            V2 a = v[idx[(i + m - 1) % m]], b = v[idx[i]], c = v[idx[(i + 1) % m]];
            double t = turn(a, b, c);
            if (t == 0) {  // b on the line a c: drop it, no triangle
                idx.erase(idx.begin() + static_cast<long>(i));
                clipped = true;
                break;
            }
            if (t < 0) continue;
            bool ear = true;
            for (size_t j = 0; j < m && ear; ++j) {
                if (j == i || j == (i + 1) % m || j == (i + m - 1) % m) continue;
                V2 p = v[idx[j]];
                if ((p.x == a.x && p.y == a.y) || (p.x == c.x && p.y == c.y)) continue;
                ear = !inside(p, a, b, c);
            }
            if (!ear) continue;
            out.push_back({a, b, c});
            idx.erase(idx.begin() + static_cast<long>(i));
            clipped = true;
            break;
        }
        if (!clipped) {
            // No ear within rounding: the hull of the rest holds it.
            std::vector<V2> rest;
            for (size_t k : idx) rest.push_back(v[k]);
            std::sort(rest.begin(), rest.end(), [](V2 p, V2 q) { return p.x < q.x || (p.x == q.x && p.y < q.y); });
            std::vector<V2> hull(2 * rest.size());
            size_t k = 0;
            for (size_t i = 0; i < rest.size(); ++i) {
                while (k >= 2 && cross(hull[k - 1] - hull[k - 2], rest[i] - hull[k - 2]) <= 0) --k;
                hull[k++] = rest[i];
            }
            for (size_t i = rest.size() - 1, lo = k + 1; i-- > 0;) {
                while (k >= lo && cross(hull[k - 1] - hull[k - 2], rest[i] - hull[k - 2]) <= 0) --k;
                hull[k++] = rest[i];
            }
            hull.resize(k > 1 ? k - 1 : k);
            out.push_back(hull);
            return out;
        }
    }
    if (idx.size() == 3 && turn(v[idx[0]], v[idx[1]], v[idx[2]]) > 0) out.push_back({v[idx[0]], v[idx[1]], v[idx[2]]});
    return out;
}

}  // namespace

Movers::Movers(int32_t count, const std::vector<Knot>& knots, const std::vector<V2>& tails,
               const std::vector<V2>& vertices, const std::vector<int32_t>& offsets,
               const std::vector<int32_t>& poly_owner, double grow, std::vector<DiscPart> discs)
    : movers_(count), discs_(std::move(discs)) {
    // Trajectory pieces from the knots (each mover's in time order; after the last, its tail).
    // A velocity component below kStill m/s moves less than 1e-8 m within the planning horizon:
    // it is zero (its square would underflow, and the closed forms divide by it).
    auto still = [](V2 v) {
        return V2{std::fabs(v.x) < kStill ? 0.0 : v.x, std::fabs(v.y) < kStill ? 0.0 : v.y};
    };
    for (size_t k = 0; k < knots.size(); ++k) {
        const Knot& a = knots[k];
        bool last = k + 1 == knots.size() || knots[k + 1].mover != a.mover;
        if (last) {
            pieces_.push_back({a.mover, a.t, kInf, a.off, still(tails[a.mover])});
        } else {
            const Knot& b = knots[k + 1];
            pieces_.push_back({a.mover, a.t, b.t, a.off, still((1.0 / (b.t - a.t)) * (b.off - a.off))});
        }
    }
    auto extend = [&](int32_t i, V2 lo, V2 hi) {
        Mover& m = movers_[i];
        m.lo = {std::min(m.lo.x, lo.x), std::min(m.lo.y, lo.y)};
        m.hi = {std::max(m.hi.x, hi.x), std::max(m.hi.y, hi.y)};
    };
    auto normal = [](V2 e) { return unit(V2{e.y, -e.x}); };
    for (size_t p = 0; p + 1 < offsets.size(); ++p) {
        int32_t owner = poly_owner[p];
        std::vector<V2> shape(vertices.begin() + offsets[p], vertices.begin() + offsets[p + 1]);
        double scale = 0;
        for (V2 q : shape) scale = std::max(scale, std::max(std::fabs(q.x), std::fabs(q.y)));
        double tiny = 1e-12 * std::max(1.0, scale);
        std::vector<std::vector<V2>> pieces = convex_pieces(shape);
        bool whole = pieces.size() == 1;
        if (grow > 0) {
            // A disc of radius `grow` at each corner adds the rounded caps to the cores below
            // (for a convex shape they belong to its one core's group).
            for (V2 q : shape)
                discs_.push_back({owner, q, grow, whole ? static_cast<int32_t>(polys_.size()) : -1});
        }
        for (const std::vector<V2>& v : pieces) {
            size_t m = v.size();
            ConvexPart part;
            part.mover = owner;
            if (grow > 0) {
                // The core 2m-gon: each corner's two neighbouring edges pushed out by `grow`.
                for (size_t k = 0; k < m; ++k) {
                    V2 prev = v[(k + m - 1) % m], here = v[k], next = v[(k + 1) % m];
                    V2 n1 = normal(here - prev), n2 = normal(next - here);
                    part.v.push_back(here + grow * n1);
                    if (norm(n1 - n2) > 1e-12) part.v.push_back(here + grow * n2);
                }
            } else {
                part.v = v;
            }
            // Half-planes of the edges that have a direction (repeated points have none).
            std::vector<V2> kept;
            for (size_t k = 0; k < part.v.size(); ++k) {
                V2 a = part.v[k], b = part.v[(k + 1) % part.v.size()];
                if (norm(b - a) <= tiny) continue;
                V2 n{b.y - a.y, a.x - b.x};
                part.n.push_back(n);
                part.c.push_back(dot(n, a));
                kept.push_back(a);
            }
            if (kept.size() < 3) continue;  // no area: forbids nothing
            part.v = kept;
            V2 lo{kInf, kInf}, hi{-kInf, -kInf};
            for (V2 q : part.v) lo = {std::min(lo.x, q.x), std::min(lo.y, q.y)}, hi = {std::max(hi.x, q.x), std::max(hi.y, q.y)};
            extend(owner, lo, hi);
            movers_[owner].polys.push_back(static_cast<int32_t>(polys_.size()));
            polys_.push_back(std::move(part));
        }
    }
    for (size_t k = 0; k < discs_.size(); ++k) {
        const DiscPart& d = discs_[k];
        if (!(d.r > 0)) continue;
        extend(d.mover, {d.c.x - d.r, d.c.y - d.r}, {d.c.x + d.r, d.c.y + d.r});
        movers_[d.mover].discs.push_back(static_cast<int32_t>(k));
    }
    for (Piece& pc : pieces_) {
        // The box the mover sweeps on the piece (unbounded along a never-ending velocity): a leg
        // or a point outside it meets nothing of the piece.
        const Mover& m = movers_[pc.mover];
        if (!(m.lo.x <= m.hi.x)) continue;
        const double lo[2] = {m.lo.x + pc.off.x, m.lo.y + pc.off.y}, hi[2] = {m.hi.x + pc.off.x, m.hi.y + pc.off.y};
        const double v[2] = {pc.vel.x, pc.vel.y};
        double slo[2], shi[2];
        for (int k = 0; k < 2; ++k) {
            double move = std::isfinite(pc.t1) ? v[k] * (pc.t1 - pc.t0) : (v[k] > 0 ? kInf : v[k] < 0 ? -kInf : 0.0);
            slo[k] = std::min(lo[k], lo[k] + move), shi[k] = std::max(hi[k], hi[k] + move);
        }
        pc.sweep_lo = {slo[0], slo[1]}, pc.sweep_hi = {shi[0], shi[1]};
    }
    for (size_t k = 0; k < pieces_.size(); ++k) {
        Mover& m = movers_[pieces_[k].mover];
        m.pieces.push_back(static_cast<int32_t>(k));
        m.knots.push_back(pieces_[k].t0);
        if (std::isfinite(pieces_[k].t1)) m.knots.push_back(pieces_[k].t1);
    }
    for (Mover& m : movers_) {
        std::sort(m.knots.begin(), m.knots.end());
        m.knots.erase(std::unique(m.knots.begin(), m.knots.end()), m.knots.end());
    }
    build_grid();
}

void Movers::build_grid() {
    V2 lo{kInf, kInf}, hi{-kInf, -kInf};
    std::vector<int32_t> bounded;
    for (size_t k = 0; k < pieces_.size(); ++k) {
        const Piece& pc = pieces_[k];
        bool finite = std::isfinite(pc.sweep_lo.x) && std::isfinite(pc.sweep_lo.y) && std::isfinite(pc.sweep_hi.x) &&
                      std::isfinite(pc.sweep_hi.y);
        if (!finite) {
            always_.push_back(static_cast<int32_t>(k));
            continue;
        }
        bounded.push_back(static_cast<int32_t>(k));
        lo = {std::min(lo.x, pc.sweep_lo.x), std::min(lo.y, pc.sweep_lo.y)};
        hi = {std::max(hi.x, pc.sweep_hi.x), std::max(hi.y, pc.sweep_hi.y)};
    }
    Grid& g = grid_;
    if (bounded.empty()) {
        g.start.assign(2, 0);
        return;
    }
    int n = std::clamp(static_cast<int>(std::ceil(2.0 * std::sqrt(static_cast<double>(bounded.size())))), 1, 128);
    double span = std::max(hi.x - lo.x, hi.y - lo.y);
    g.x0 = lo.x, g.y0 = lo.y, g.cell = span > 0 ? span / n : 1.0;
    g.nx = std::max(1, static_cast<int>(std::ceil((hi.x - lo.x) / g.cell)));
    g.ny = std::max(1, static_cast<int>(std::ceil((hi.y - lo.y) / g.cell)));
    g.nx = std::min(g.nx, 128), g.ny = std::min(g.ny, 128);
    std::vector<int32_t> count(static_cast<size_t>(g.nx) * g.ny + 1, 0);
    auto cells = [&](const Piece& pc, auto&& fn) {
        int i0 = g.cx(pc.sweep_lo.x), i1 = g.cx(pc.sweep_hi.x), j0 = g.cy(pc.sweep_lo.y), j1 = g.cy(pc.sweep_hi.y);
        for (int j = j0; j <= j1; ++j)
            for (int i = i0; i <= i1; ++i) fn(j * g.nx + i);
    };
    for (int32_t k : bounded) cells(pieces_[k], [&](int c) { ++count[c + 1]; });
    for (size_t c = 1; c < count.size(); ++c) count[c] += count[c - 1];
    g.start = count;
    g.items.assign(count.back(), 0);
    for (int32_t k : bounded) cells(pieces_[k], [&](int c) { g.items[count[c]++] = k; });
}

void Movers::candidates(V2 lo, V2 hi, std::vector<int32_t>& out) const {
    out.clear();
    const Grid& g = grid_;
    bool one_cell = true;
    if (!g.items.empty()) {
        int i0 = g.cx(lo.x), i1 = g.cx(hi.x), j0 = g.cy(lo.y), j1 = g.cy(hi.y);
        one_cell = i0 == i1 && j0 == j1;
        for (int j = j0; j <= j1; ++j)
            for (int i = i0; i <= i1; ++i) out.insert(out.end(), g.begin(i, j), g.end(i, j));
    }
    out.insert(out.end(), always_.begin(), always_.end());
    // One cell lists each piece once, and after it the unbounded ones (never in a cell): sorted
    // runs that need merging, not a sort. Several cells repeat pieces.
    if (one_cell) {
        if (!always_.empty())
            std::inplace_merge(out.begin(), out.end() - static_cast<std::ptrdiff_t>(always_.size()), out.end());
        return;
    }
    std::sort(out.begin(), out.end());
    out.erase(std::unique(out.begin(), out.end()), out.end());
}

V2 Movers::offset_at(int32_t i, double t) const {
    const Mover& m = movers_[i];
    if (m.pieces.empty()) return {0, 0};
    const Piece& first = pieces_[m.pieces.front()];
    if (t <= first.t0) return first.off;
    for (int32_t k : m.pieces) {
        const Piece& pc = pieces_[k];
        if (t <= pc.t1) return pc.off + (t - pc.t0) * pc.vel;
    }
    const Piece& last = pieces_[m.pieces.back()];
    return last.off + (last.t1 - last.t0) * last.vel;
}

bool Movers::window(const Piece& pc, V2 box_lo, V2 box_hi, double t_from, double& ta, double& tb, V2& off) const {
    if (box_hi.x < pc.sweep_lo.x || box_lo.x > pc.sweep_hi.x || box_hi.y < pc.sweep_lo.y || box_lo.y > pc.sweep_hi.y)
        return false;
    const Mover& m = movers_[pc.mover];
    if (m.polys.empty() && m.discs.empty()) return false;
    double start = std::max(pc.t0, t_from);
    if (pc.t1 < start) return false;
    V2 o = pc.off + (start - pc.t0) * pc.vel;
    ta = start, tb = pc.t1;
    const double lo[2] = {m.lo.x, m.lo.y}, hi[2] = {m.hi.x, m.hi.y};
    const double blo[2] = {box_lo.x, box_lo.y}, bhi[2] = {box_hi.x, box_hi.y};
    const double oo[2] = {o.x, o.y}, vv[2] = {pc.vel.x, pc.vel.y};
    for (int k = 0; k < 2; ++k) {
        double a = blo[k] - hi[k] - oo[k], b = bhi[k] - lo[k] - oo[k];  // need a <= v (t - start) <= b
        if (vv[k] == 0) {
            if (a > 0 || b < 0) return false;
            continue;
        }
        double x = a / vv[k], y = b / vv[k];
        ta = std::max(ta, start + std::min(x, y));
        tb = std::min(tb, start + std::max(x, y));
    }
    bool moving = pc.vel.x != 0 || pc.vel.y != 0;
    if (moving ? !(ta < tb) : !(ta <= tb)) return false;
    off = pc.off + (ta - pc.t0) * pc.vel;
    return true;
}

namespace {

// Narrows [lo, hi] to where c0 + c1 tau lies in [a, b]; false when nothing is left.
bool narrow(double c0, double c1, double a, double b, double& lo, double& hi) {
    if (c1 == 0) return a <= c0 && c0 <= b;
    double x = (a - c0) / c1, y = (b - c0) / c1;
    lo = std::max(lo, std::min(x, y));
    hi = std::min(hi, std::max(x, y));
    return lo <= hi;
}

}  // namespace

bool Movers::near_leg(const Mover& m, V2 a, V2 u, double length, V2 w, double& ta, double& tb, V2& off) const {
    // The circle around the envelope's time-0 bounds, moving with the piece, against the leg's
    // line: its distance across and its place along are linear in time, so the times it can
    // touch the leg form one interval. Padded, so rounding never drops a contact.
    V2 half = 0.5 * (m.hi - m.lo);
    V2 q0 = 0.5 * (m.lo + m.hi) + off - a;  // the circle's centre at ta, from the leg's start
    double pad = 1e-9 * (norm(q0) + norm(half) + length) + 1e-12;
    double R = norm(half) + pad;
    double lo = 0, hi = tb - ta;
    if (!narrow(cross(u, q0), cross(u, w), -R, R, lo, hi)) return false;
    if (!narrow(dot(u, q0), dot(u, w), -R, length + R, lo, hi)) return false;
    if (w.x == 0 && w.y == 0) return true;  // still: the whole window or nothing
    double t0 = ta;
    ta = t0 + lo, tb = std::min(tb, t0 + hi), off = off + lo * w;
    return ta <= tb;
}

void Movers::leg_regions(V2 a, V2 b, double t_from, LegRegions& out) const {
    out.regions.clear();
    out.pool.clear();
    V2 d = b - a;
    double length = norm(d);
    V2 u = length > 0 ? (1.0 / length) * d : V2{1, 0};
    V2 box_lo{std::min(a.x, b.x), std::min(a.y, b.y)}, box_hi{std::max(a.x, b.x), std::max(a.y, b.y)};
    const int64_t stride = static_cast<int64_t>(polys_.size() + discs_.size());
    for_each_window(box_lo, box_hi, t_from, [&](int32_t pi, const Piece& pc, double ta, double tb, V2 off) {
        const Mover& m = movers_[pc.mover];
        if (!near_leg(m, a, u, length, pc.vel, ta, tb, off)) return;
        int64_t base = static_cast<int64_t>(pi) * stride;
        for (int32_t k : m.polys) polygon_regions(polys_[k], a, u, length, off, pc.vel, ta, tb, base + k, out);
        for (int32_t k : m.discs) {
            const DiscPart& d = discs_[k];
            int64_t group = base + (d.part >= 0 ? d.part : static_cast<int64_t>(polys_.size()) + k);
            disc_regions(d, a, u, length, off, pc.vel, ta, tb, group, out);
        }
    });
}

void Movers::polygon_regions(const ConvexPart& part, V2 a, V2 u, double length, V2 off, V2 w, double ta,
                             double tb, int64_t group, LegRegions& out) const {
    V2 base = a - off;  // the robot at s = 0, t = ta, in the obstacle's time-0 frame
    size_t m = part.n.size();
    Region r;
    r.mover = part.mover;
    r.group = group;
    if (w.x == 0 && w.y == 0) {
        // Standing still on [ta, tb]: an s-interval for the whole window.
        double s_lo = 0, s_hi = length;
        for (size_t k = 0; k < m; ++k) {
            double nu = dot(part.n[k], u), rhs = part.c[k] - dot(part.n[k], base);
            if (nu > 0) s_hi = std::min(s_hi, rhs / nu);
            else if (nu < 0) s_lo = std::max(s_lo, rhs / nu);
            else if (rhs <= 0) return;
        }
        if (!(s_hi > s_lo)) return;
        r.kind = Region::band, r.s_lo = s_lo, r.s_hi = s_hi, r.t_lo = ta, r.t_hi = tb;
        out.regions.push_back(r);
        return;
    }
    tb = std::min(tb, kTimeCap);
    std::vector<V2>&poly = out.clip_poly, &scratch = out.clip_out;
    poly.clear();
    double det = cross(w, u);  // the map (s, t) -> x is invertible when the obstacle crosses the leg
    if (std::fabs(det) > 1e-6) {
        // The preimage of the part under x = base + s u - (t - ta) w, clipped to the leg and window.
        double smin = kInf, smax = -kInf, tmin = kInf, tmax = -kInf;
        for (V2 q : part.v) {
            V2 dd = q - base;
            double s = (w.x * dd.y - w.y * dd.x) / det, t = ta + (u.x * dd.y - u.y * dd.x) / det;
            poly.push_back({s, t});
            smin = std::min(smin, s), smax = std::max(smax, s), tmin = std::min(tmin, t), tmax = std::max(tmax, t);
        }
        if (smax <= 0 || smin >= length || tmax <= ta || tmin >= tb) return;
        if (det < 0) std::reverse(poly.begin(), poly.end());  // the map flips orientation
        const V2 normals[4] = {{-1, 0}, {1, 0}, {0, -1}, {0, 1}};
        const double offs[4] = {0.0, length, -ta, tb};
        for (int k = 0; k < 4; ++k) {
            clip_convex(poly, normals[k], offs[k], scratch);
            if (poly.size() < 3) return;
        }
    } else {
        // Moving along the leg: n . (base + s u - w (t - ta)) < c, plane by plane.
        poly = {{0, ta}, {length, ta}, {length, tb}, {0, tb}};
        for (size_t k = 0; k < m; ++k) {
            double nu = dot(part.n[k], u), nw = dot(part.n[k], w);
            double rhs = part.c[k] - dot(part.n[k], base) - nw * ta;
            clip_convex(poly, {nu, -nw}, rhs, scratch);
            if (poly.size() < 3) return;
        }
    }
    out.add_polygon(r, poly);
}

void Movers::disc_regions(const DiscPart& disc, V2 a, V2 u, double length, V2 off, V2 w, double ta, double tb,
                          int64_t group, LegRegions& out) const {
    // x = q0 + s u - w (t - ta): the robot relative to the disc's centre.
    V2 q0 = a - disc.c - off;
    double R = disc.r;
    Region r;
    r.mover = disc.mover;
    r.group = group;
    double along = dot(q0, u), across = cross(u, q0);
    if (w.x == 0 && w.y == 0) {
        double h2 = R * R - across * across;
        if (!(h2 > 0)) return;
        double h = std::sqrt(h2);
        double s_lo = std::max(0.0, -along - h), s_hi = std::min(length, -along + h);
        if (!(s_hi > s_lo)) return;
        r.kind = Region::band, r.s_lo = s_lo, r.s_hi = s_hi, r.t_lo = ta, r.t_hi = tb;
        out.regions.push_back(r);
        return;
    }
    tb = std::min(tb, kTimeCap);
    double wn = cross(u, w), wu = dot(w, u);
    if (std::fabs(wn) <= kParallel * norm(w)) {
        // Along the leg: inside the disc only if |x . u| < sqrt(R^2 - (x . n)^2); taking the
        // smallest |x . n| over the window gives a strip that holds the true region.
        double T = tb - ta;
        double n0 = across, n1 = across - wn * T;
        double nmin = (n0 > 0) != (n1 > 0) ? 0.0 : std::min(std::fabs(n0), std::fabs(n1));
        double h2 = R * R - nmin * nmin;
        if (!(h2 > 0)) return;
        double h = std::sqrt(h2);
        // |s + along - wu (t - ta)| < h
        std::vector<V2>&poly = out.clip_poly, &scratch = out.clip_out;
        poly.assign({{0, ta}, {length, ta}, {length, tb}, {0, tb}});
        clip_convex(poly, {1, -wu}, h - along - wu * ta, scratch);
        if (poly.size() >= 3) clip_convex(poly, {-1, wu}, h + along + wu * ta, scratch);
        if (poly.size() < 3) return;
        out.add_polygon(r, poly);
        return;
    }
    r.kind = Region::ellipse;
    r.q0 = q0, r.u = u, r.w = w, r.r = R, r.t_lo = ta, r.t_hi = tb, r.length = length;
    double lo, hi;
    if (!ellipse_extremes(r, 0.0, length, 1.0, 0.0, lo, hi) || !(hi > lo)) return;
    r.s_lo = lo, r.s_hi = hi;
    out.regions.push_back(r);
}

void Movers::standing(V2 p, double t_from, std::vector<Interval>& out) const {
    for_each_window(p, p, t_from, [&](int32_t, const Piece& pc, double ta, double tb, V2 off) {
        const Mover& m = movers_[pc.mover];
        V2 w = pc.vel;
        for (int32_t k : m.polys) {
            const ConvexPart& part = polys_[k];
            // n . (p - off - w (t - ta)) < c  <=>  kk (t - ta) < rr  with  kk = -(n . w)
            double lo = ta, hi = tb;
            bool never = false;
            for (size_t e = 0; e < part.n.size(); ++e) {
                double kk = -dot(part.n[e], w), rr = part.c[e] - dot(part.n[e], p - off);
                if (kk == 0) {
                    if (rr <= 0) {
                        never = true;
                        break;
                    }
                    continue;
                }
                double bound = ta + rr / kk;
                if (kk < 0) lo = std::max(lo, bound);
                else hi = std::min(hi, bound);
            }
            if (!never && hi > lo) out.push_back({lo, hi, pc.mover});
        }
        for (int32_t k : m.discs) {
            const DiscPart& dsc = discs_[k];
            V2 d = p - dsc.c - off;  // |d - w t'|^2 < r^2
            if (w.x == 0 && w.y == 0) {
                if (dot(d, d) < dsc.r * dsc.r) out.push_back({ta, tb, pc.mover});
                continue;
            }
            double a, b;
            if (!line_circle(d, -1.0 * w, dsc.r, a, b)) continue;
            double lo = ta + std::max(a, 0.0), hi = std::min(tb, ta + b);
            if (hi > lo) out.push_back({lo, hi, pc.mover});
        }
    });
}

}  // namespace detour
