// Moving obstacles and the regions they forbid in the (arc length, time) plane of a straight leg.
//
// A moving obstacle is its envelope — the set the robot's centre must stay out of — translated
// along a piecewise-linear trajectory. The envelope is kept exact, as convex pieces of two kinds:
//
// - convex polygons (a point robot's obstacle, a paper box envelope, or the core of a rounded
//   polygon: the 2m-gon of a convex piece's edges pushed out by s);
// - discs (a circle obstacle grown by s, or a rounded polygon's corner of radius s).
//
// A convex piece P grown by s is exactly that core 2m-gon plus the discs of radius s at P's
// corners (the core holds everything but the circular caps, and each cap lies in its corner's
// disc), so no arc is ever polygonised.
//
// On a leg a -> b (unit direction u, length L) at arc length s and time t, the robot meets a piece
// translated by o(t) = off + w (t - ta) on one linear piece [ta, tb] of the trajectory when
// x = a + s u - o(t) lies in the piece's interior. That is affine in (s, t), so a polygon forbids
// an open convex polygon of the (s, t) plane (clipped to the leg and the piece) and a disc forbids
// the interior of an ellipse (or, when the obstacle moves along the leg, a strip). Two exact
// queries answer every timing question (timing.hpp): when is standing at s forbidden, and which
// departure times from s0 at full speed hit the region before s1?
#pragma once

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>
#include <vector>

#include "geometry.hpp"
#include "static_map.hpp"

namespace detour {

constexpr double kInf = std::numeric_limits<double>::infinity();

// One linear piece of a trajectory: on [t0, t1] (t1 may be inf) the offset from the time-0
// placement is off + vel (t - t0).
struct Piece {
    int32_t mover;
    double t0, t1;
    V2 off, vel;
    V2 sweep_lo{-kInf, -kInf}, sweep_hi{kInf, kInf};  // bounds of all the mover covers on the piece
};

// A convex polygon, counter-clockwise, with its half-planes: interior is n[k] . x < c[k].
struct ConvexPart {
    int32_t mover;
    std::vector<V2> v;
    std::vector<V2> n;
    std::vector<double> c;
};

struct DiscPart {
    int32_t mover;
    V2 c;
    double r;
    int32_t part = -1;  // the convex polygon whose corner it rounds, -1 for a circle obstacle
};

// A trajectory knot: the mover's offset at time t (knots of one mover in time order, from 0).
struct Knot {
    int32_t mover;
    double t;
    V2 off;
};

struct Mover {
    std::vector<int32_t> polys, discs, pieces;
    V2 lo{kInf, kInf}, hi{-kInf, -kInf};  // bounds of its envelope at time 0
    std::vector<double> knots;            // the times its trajectory bends or stops
};

// An open forbidden region of one leg.
struct Region {
    enum Kind : uint8_t { poly, band, ellipse };
    Kind kind;
    int32_t mover;
    // Regions of one convex piece of the envelope on one trajectory piece share a group: their
    // union is convex (the preimage of a convex set under an affine map), so a robot needs one
    // stopping point before the group, not one per region.
    int64_t group = 0;
    // band: (s_lo, s_hi) x (t_lo, t_hi); poly: vertices [begin, end) of the leg's pool, columns
    // s and t; ellipse: |q0 + s u - w (t - t_lo)| < r with t_lo < t < t_hi and 0 < s < length.
    // Every kind keeps its extent along the leg in (s_lo, s_hi).
    double s_lo = 0, s_hi = 0, t_lo = 0, t_hi = 0;
    int32_t begin = 0, end = 0;
    V2 q0, u, w;
    double r = 0, length = 0;
};

// The regions of one leg; polygon vertices in one pool. Not for sharing between threads (its
// queries reuse scratch buffers).
class LegRegions {
  public:
    std::vector<Region> regions;
    std::vector<V2> pool;  // (s, t) vertices of the polygon regions
    // Scratch of Movers::leg_regions while it clips the regions' polygons (a search clips
    // thousands: kept here, with the regions it reuses, rather than allocated each time).
    std::vector<V2> clip_poly, clip_out;

    void add_polygon(Region r, const std::vector<V2>& poly);
    // Smallest arc length of region k (where a robot coming from s = 0 would first meet it).
    double s_min(const Region& r) const;
    // Open interval of times standing at s is forbidden by region k; false if none.
    bool standing(const Region& r, double s, double& lo, double& hi) const;
    // Open interval of departure times from s0 at `speed` that hit the region before s1 (s0 < s1).
    bool departures(const Region& r, double s0, double s1, double speed, double& lo, double& hi) const;
    // Open interval of times the region spans (its extent along t).
    bool time_span(const Region& r, double& lo, double& hi) const;
};

class Movers {
  public:
    // knots: every mover's trajectory knots (grouped by mover, in time order, the first at 0);
    // tails: each mover's velocity after its last knot; polygons: simple CCW polygons
    // (concatenated, polygon p owning [offsets[p], offsets[p+1])), split into convex pieces and
    // grown by `grow` (0: the polygon itself); discs: centre and radius as given (already grown).
    Movers(int32_t count, const std::vector<Knot>& knots, const std::vector<V2>& tails,
           const std::vector<V2>& vertices, const std::vector<int32_t>& offsets,
           const std::vector<int32_t>& poly_owner, double grow, std::vector<DiscPart> discs);

    bool empty() const { return pieces_.empty(); }
    const Mover& mover(int32_t i) const { return movers_[i]; }
    // Offset of mover i at time t (its time-0 placement before 0).
    V2 offset_at(int32_t i, double t) const;
    // The largest speed of mover i on any of its pieces (m/s).
    double top_speed(int32_t i) const {
        double v = 0;
        for (int32_t k : movers_[i].pieces) v = std::max(v, norm(pieces_[k].vel));
        return v;
    }

    // Forbidden regions of the leg a -> b from t_from on.
    LegRegions leg_regions(V2 a, V2 b, double t_from) const {
        LegRegions out;
        leg_regions(a, b, t_from, out);
        return out;
    }
    // The same into `out` (cleared first), so a caller building many legs reuses its buffers.
    void leg_regions(V2 a, V2 b, double t_from, LegRegions& out) const;
    // Forbidden open intervals of standing at p from t_from on: (lo, hi, mover) triples appended.
    struct Interval {
        double lo, hi;
        int32_t mover;
    };
    void standing(V2 p, double t_from, std::vector<Interval>& out) const;


  private:
    // Pieces whose swept box may overlap [lo, hi], in index order (a grid of the swept boxes;
    // the pieces whose sweep is unbounded are always candidates).
    void candidates(V2 lo, V2 hi, std::vector<int32_t>& out) const;
    void build_grid();
    // fn(piece index, piece, ta, tb, offset at ta) for every piece whose mover can be over the box
    // [lo, hi] during [ta, tb] (from t_from on), in index order.
    template <class Fn>
    void for_each_window(V2 lo, V2 hi, double t_from, Fn&& fn) const {
        thread_local std::vector<int32_t> near;  // per thread: fn must not call back in
        candidates(lo, hi, near);
        for (int32_t pi : near) {
            double ta, tb;
            V2 off;
            if (window(pieces_[pi], lo, hi, t_from, ta, tb, off)) fn(pi, pieces_[pi], ta, tb, off);
        }
    }

    // Sub-interval [ta, tb] of piece k's time when its mover's bounds can overlap the box.
    bool window(const Piece& pc, V2 box_lo, V2 box_hi, double t_from, double& ta, double& tb, V2& off) const;
    // Narrows the piece's window [ta, tb] (offset `off` at ta, velocity w) to the times mover m
    // can touch the leg a + s u, 0 <= s <= length; false when it never does.
    bool near_leg(const Mover& m, V2 a, V2 u, double length, V2 w, double& ta, double& tb, V2& off) const;
    void polygon_regions(const ConvexPart& part, V2 a, V2 u, double length, V2 off, V2 w, double ta,
                         double tb, int64_t group, LegRegions& out) const;
    void disc_regions(const DiscPart& disc, V2 a, V2 u, double length, V2 off, V2 w, double ta, double tb,
                      int64_t group, LegRegions& out) const;

    std::vector<Mover> movers_;
    std::vector<Piece> pieces_;
    std::vector<ConvexPart> polys_;
    std::vector<DiscPart> discs_;
    Grid grid_;                    // piece ids by swept box
    std::vector<int32_t> always_;  // pieces with an unbounded sweep
};

// Clip the convex polygon `poly` to the half-plane n . x <= c (Sutherland–Hodgman, one plane).
void clip_convex(std::vector<V2>& poly, V2 n, double c, std::vector<V2>& scratch);

}  // namespace detour
