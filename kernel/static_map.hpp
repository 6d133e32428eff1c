// The prepared static map: obstacle features on a uniform grid, and the circles a shortest path
// can wrap ("nodes").
//
// The robot's centre must keep s = radius + clearance from every obstacle. The forbidden region
// of an obstacle P is {x : dist(x, P) < s} (its Minkowski sum with the safety disc), so a segment
// or an arc is free exactly when its distance to every obstacle is at least s; no envelope is
// built. Its boundary is straight offset edges and circular arcs of radius s around the convex
// corners (radius r + s around a circle obstacle): a shortest path bends only along those arcs,
// so the nodes are the corner circles and the obstacle circles, and the path's pieces are
// segments tangent to two of them and arcs along one.
//
// With s at or below the tolerance the robot is a point: the forbidden region is the obstacles'
// interiors, so a segment may run along an edge or touch a corner and is blocked only when it
// passes through an interior; the corner circles have radius 0.
//
// Immutable once built, but for the memo of what searches learn of the map alone
// (tangent_memo.hpp), which is filled lazily and safely from any thread: queries keep their
// scratch (seen-stamps, caches) in their own objects, so any number of threads may query one map.
#pragma once

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <vector>

#include "geometry.hpp"
#include "tangent_memo.hpp"

namespace detour {

struct Edge {
    V2 a, b;
    int32_t polygon;
};

struct Disc {
    V2 c;
    double r;
};

// A circle a path may wrap: centre, radius (s, r + s, or 0 for a point robot's corner) and the
// directions along which a path may pass it tangentially. A corner's path direction, times the
// wrap sign, lies in the cone from `ein` to `eout` (the polygon's edge directions there, whose
// outward normals bound the arc); a circle obstacle's is unconstrained (`full`).
struct Node {
    V2 c;
    double rho;
    V2 ein, eout;
    double turn;  // the cone's width, radians (2 pi when full)
    bool full;
};

// A uniform grid over the map's bounds; cell (i, j) holds the ids inserted over it (CSR).
struct Grid {
    double x0 = 0, y0 = 0, cell = 1;
    int nx = 1, ny = 1;
    std::vector<int32_t> start;  // nx * ny + 1
    std::vector<int32_t> items;

    // Cell column (row) of x (y), clamped to the grid; 0 for NaN.
    int cx(double x) const { return clamp_cell((x - x0) / cell, nx); }
    int cy(double y) const { return clamp_cell((y - y0) / cell, ny); }
    static int clamp_cell(double v, int n) {
        v = std::floor(v);
        if (!(v >= 0)) return 0;
        return v >= n - 1 ? n - 1 : static_cast<int>(v);
    }
    const int32_t* begin(int i, int j) const { return items.data() + start[j * nx + i]; }
    const int32_t* end(int i, int j) const { return items.data() + start[j * nx + i + 1]; }
    // fn(i, j) for the cells of ring r round cell (i0, j0) (Chebyshev distance r; ring 0 is the
    // cell itself) that lie in the grid.
    template <class Fn>
    void for_ring(int i0, int j0, int r, Fn&& fn) const {
        if (r == 0) {
            fn(i0, j0);
            return;
        }
        for (int i = i0 - r; i <= i0 + r; ++i) {
            if (i < 0 || i >= nx) continue;
            if (j0 - r >= 0) fn(i, j0 - r);
            if (j0 + r < ny) fn(i, j0 + r);
        }
        for (int j = j0 - r + 1; j <= j0 + r - 1; ++j) {
            if (j < 0 || j >= ny) continue;
            if (i0 - r >= 0) fn(i0 - r, j);
            if (i0 + r < nx) fn(i0 + r, j);
        }
    }
};

struct Box {
    double x0, y0, x1, y1;
};

class Deadline;
// A grid over `bounds` with about two boxes a cell (never less than `min_cell`), holding box k
// in every cell it overlaps.
Grid build_grid(const std::vector<Box>& boxes, Box bounds, double min_cell, Deadline& deadline);

// A deadline, checked cheaply: the clock is read every `stride` calls.
class Deadline {
  public:
    explicit Deadline(double seconds);
    bool expired();  // true once the deadline has passed (sticky)
    bool limited() const { return limited_; }

  private:
    bool limited_;
    bool hit_ = false;
    int count_ = 0;
    double end_;
};

struct Expired {};  // thrown inside the kernel when a Deadline expires; never crosses the binding

// Per-query scratch of the segment tests (dedupes features met in several cells).
struct Scratch {
    std::vector<uint32_t> seen;
    std::vector<uint32_t> seen_cell;  // cells of a grid (reach: many rays cross one cell)
    std::vector<int32_t> near;        // features near a polyline (polyline_free)
    uint32_t stamp = 0;
    uint64_t checks = 0;
    // A new stamp for `n` items (and `cells` cells): none is marked seen.
    void begin(size_t n, size_t cells = 0) {
        if (seen.size() < n) seen.assign(n, 0);
        if (seen_cell.size() < cells) seen_cell.assign(cells, 0);
        if (++stamp == 0) {
            std::fill(seen.begin(), seen.end(), 0);
            std::fill(seen_cell.begin(), seen_cell.end(), 0);
            stamp = 1;
        }
    }
};

class StaticMap {
  public:
    // polygons: vertices (counter-clockwise, not closed) concatenated, polygon p owning
    // [offsets[p], offsets[p + 1]); discs: centre and radius; workspace: min_x, min_y, max_x,
    // max_y, or none; memo_bytes: the budget of the searches' memo (negative: the default, see
    // the constructor); reach_from: how many circles a band of the node grid must hold for the
    // search to prune it by reach (negative: kReachFrom; 0: always). Throws Expired when
    // `deadline` passes.
    StaticMap(const std::vector<V2>& vertices, const std::vector<int32_t>& offsets,
              const std::vector<Disc>& discs, double safety, double tol, bool has_workspace,
              const double workspace[4], Deadline& deadline, int64_t memo_bytes = -1,
              int32_t reach_from = -1);

    // Is segment a b free? `thr` is the clearance it must keep (the map's `need()` for ordinary
    // segments; less for one that leaves a start touching an obstacle).
    bool segment_free(V2 a, V2 b, double thr, Scratch& scratch) const;
    // Is every segment of the polyline free (as segment_free)? The features near its bounding box
    // are gathered once for all its segments: for the short pieces of a circumscribed arc.
    bool polyline_free(const std::vector<V2>& pts, double thr, Scratch& scratch) const;
    // Is the arc free (clearance `need()` from every obstacle, inside the workspace)?
    bool arc_free(const Arc& arc, Scratch& scratch) const;
    // Is p outside every forbidden region (touching allowed) and inside the workspace?
    bool point_free(V2 p, Scratch& scratch) const;
    // Distance from p to the nearest obstacle, capped at `cap`.
    double clearance(V2 p, double cap, Scratch& scratch) const;
    // How far a free tangent leaving node v's circle wrapped sigma can run, by direction (see
    // Reach in tangent_memo.hpp; static_map.cpp says how it is bounded). Tightens `out` (fresh,
    // or from an earlier call for the same circle) with the obstacles up to about `within` from
    // the circle: the bounds hold everywhere, farther obstacles would only lower them beyond.
    void reach(int32_t v, int sigma, double within, Reach& out, Scratch& scratch) const;
    bool in_workspace(V2 p) const {  // inline: the search asks it of every candidate
        return !has_workspace_ ||
               (p.x >= ws_[0] - tol_ && p.x <= ws_[2] + tol_ && p.y >= ws_[1] - tol_ && p.y <= ws_[3] + tol_);
    }

    double need() const { return point_mode_ ? 0.0 : safety_ - tol_; }
    // A band holding this many circles (or more) is pruned by reach (see shortest_path.cpp): below
    // it, gathering the band whole is cheaper than bounding it.
    static constexpr int32_t kReachFrom = 192;
    int32_t reach_from() const { return reach_from_; }
    bool point_mode() const { return point_mode_; }
    double safety() const { return safety_; }
    double tol() const { return tol_; }
    double max_rho() const { return max_rho_; }
    size_t feature_count() const { return edges_.size() + discs_.size(); }
    // Bytes the map holds, its memo counted at the most it may grow to (what a cache of maps
    // counts against its budget).
    size_t memory_bytes() const { return structure_bytes() + memo_.budget(); }
    // The shortest-path search's memo of this map (tangent_memo.hpp).
    TangentMemo& tangent_memo() const { return memo_; }
    const std::vector<Node>& nodes() const { return nodes_; }
    const Grid& node_grid() const { return node_grid_; }
    const std::vector<Edge>& edges() const { return edges_; }
    const std::vector<Disc>& discs() const { return discs_; }
    const std::vector<int32_t>& offsets() const { return offsets_; }
    const std::vector<V2>& vertices() const { return vertices_; }

  private:
    size_t structure_bytes() const {
        auto grid = [](const Grid& g) { return (g.start.capacity() + g.items.capacity()) * sizeof(int32_t); };
        return sizeof(*this) + vertices_.capacity() * sizeof(V2) + offsets_.capacity() * sizeof(int32_t) +
               edges_.capacity() * sizeof(Edge) + discs_.capacity() * sizeof(Disc) +
               nodes_.capacity() * sizeof(Node) + convex_.capacity() + bounding_.capacity() * sizeof(Disc) +
               grid(grid_) + grid(node_grid_) + grid(shape_grid_);
    }
    bool feature_blocks(int32_t f, V2 a, V2 b, double thr, Scratch& scratch) const;
    bool polygon_interior_hit(int32_t p, V2 a, V2 b) const;
    // Lowers out.d[s] to `far` for each sector s of rays every one of which passes through shape
    // q (a polygon id, or a disc id offset by the polygon count) within `far` (reach()).
    void block_rays(int32_t q, V2 c, double k, Reach& out) const;
    // Is q inside polygon p and farther than the tolerance from its boundary? With `clear` the
    // caller knows q is farther than that from every edge, and only the crossings are counted.
    bool strictly_inside_polygon(int32_t p, V2 q, bool clear = false) const;
    // Is p strictly inside some obstacle (shape `except` aside: polygons, then discs)? `clear`:
    // as strictly_inside_polygon's.
    bool inside_shape(V2 p, int32_t except, bool clear = false) const;
    // Distance from p to the nearest edge or disc of the obstacles, capped at `cap` (0 inside a
    // disc; a point inside a polygon is measured to its boundary).
    double boundary_distance(V2 p, double cap, Scratch& scratch) const;
    // clearance() of p given its boundary_distance().
    double clearance_from(V2 p, double boundary) const;

    std::vector<V2> vertices_;
    std::vector<int32_t> offsets_;
    std::vector<Edge> edges_;
    std::vector<Disc> discs_;
    std::vector<Node> nodes_;
    std::vector<uint8_t> convex_;  // by polygon: every corner convex (or straight)
    std::vector<Disc> bounding_;   // by shape (polygons, then discs): a circle round it
    Box reach_box_;                // holds every tangent: the node circles, within the workspace
    Grid grid_;       // features: edge ids, then disc ids offset by edges_.size()
    Grid node_grid_;  // node ids by centre
    Grid shape_grid_; // polygon ids, then disc ids offset by the polygon count, by their bounds
    double safety_, tol_, max_rho_ = 0;
    bool point_mode_;
    bool has_workspace_;
    int32_t reach_from_;
    double ws_[4];
    mutable TangentMemo memo_;
};

}  // namespace detour
