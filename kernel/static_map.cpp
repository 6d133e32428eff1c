#include "static_map.hpp"

#include <chrono>
#include <limits>

#include "arcs.hpp"

namespace detour {

namespace {

double now_seconds() {
    using clock = std::chrono::steady_clock;
    return std::chrono::duration<double>(clock::now().time_since_epoch()).count();
}

}  // namespace

Grid build_grid(const std::vector<Box>& boxes, Box bounds, double min_cell, Deadline& deadline) {
    Grid g;
    double w = std::max(bounds.x1 - bounds.x0, 1e-9), h = std::max(bounds.y1 - bounds.y0, 1e-9);
    size_t n = std::max<size_t>(boxes.size(), 1);
    double cell = std::max(std::sqrt(w * h / static_cast<double>(n)) * 1.5, min_cell);
    // Never more than a few cells per box (and a sane total) whatever the shapes' sizes.
    double max_cells = std::min(4.0 * static_cast<double>(n) + 64.0, 4.0e6);
    while ((w / cell + 1) * (h / cell + 1) > max_cells) cell *= 1.5;
    g.x0 = bounds.x0, g.y0 = bounds.y0, g.cell = cell;
    g.nx = std::max(1, static_cast<int>(std::ceil(w / cell)));
    g.ny = std::max(1, static_cast<int>(std::ceil(h / cell)));
    std::vector<int32_t> count(static_cast<size_t>(g.nx) * g.ny + 1, 0);
    for (const Box& b : boxes) {
        for (int j = g.cy(b.y0); j <= g.cy(b.y1); ++j)
            for (int i = g.cx(b.x0); i <= g.cx(b.x1); ++i) ++count[j * g.nx + i];
        if (deadline.expired()) throw Expired{};
    }
    g.start.assign(count.size(), 0);
    for (size_t k = 0; k + 1 < count.size(); ++k) g.start[k + 1] = g.start[k] + count[k];
    g.items.resize(g.start.back());
    std::vector<int32_t> fill(g.start.begin(), g.start.end() - 1);
    for (size_t k = 0; k < boxes.size(); ++k) {
        const Box& b = boxes[k];
        for (int j = g.cy(b.y0); j <= g.cy(b.y1); ++j)
            for (int i = g.cx(b.x0); i <= g.cx(b.x1); ++i) g.items[fill[j * g.nx + i]++] = static_cast<int32_t>(k);
        if (deadline.expired()) throw Expired{};
    }
    return g;
}

namespace {

// Visits the cells segment a b passes through (Amanatides & Woo); stops when fn returns false.
template <class F>
bool walk_cells(const Grid& g, V2 a, V2 b, F&& fn) {
    int i = g.cx(a.x), j = g.cy(a.y);
    int ie = g.cx(b.x), je = g.cy(b.y);
    V2 d = b - a;
    int si = d.x > 0 ? 1 : (d.x < 0 ? -1 : 0), sj = d.y > 0 ? 1 : (d.y < 0 ? -1 : 0);
    const double inf = std::numeric_limits<double>::infinity();
    double tdx = si ? g.cell / std::fabs(d.x) : inf, tdy = sj ? g.cell / std::fabs(d.y) : inf;
    double nxb = g.x0 + (i + (si > 0 ? 1 : 0)) * g.cell, nyb = g.y0 + (j + (sj > 0 ? 1 : 0)) * g.cell;
    double tx = si ? (nxb - a.x) / d.x : inf, ty = sj ? (nyb - a.y) / d.y : inf;
    int guard = g.nx + g.ny + 4;
    while (true) {
        if (!fn(i, j)) return false;
        if ((i == ie && j == je) || --guard < 0) return true;
        if (tx < ty) {
            i += si, tx += tdx;
        } else {
            j += sj, ty += tdy;
        }
        if (i < 0 || j < 0 || i >= g.nx || j >= g.ny) return true;
    }
}

}  // namespace

Deadline::Deadline(double seconds)
    : limited_(std::isfinite(seconds)), end_(limited_ ? now_seconds() + seconds : 0.0) {}

bool Deadline::expired() {
    if (!limited_) return false;
    if (hit_) return true;
    if ((++count_ & 63) == 0 && now_seconds() > end_) hit_ = true;
    return hit_;
}

StaticMap::StaticMap(const std::vector<V2>& vertices, const std::vector<int32_t>& offsets,
                     const std::vector<Disc>& discs, double safety, double tol, bool has_workspace,
                     const double workspace[4], Deadline& deadline, int64_t memo_bytes, int32_t reach_from)
    : vertices_(vertices), offsets_(offsets), discs_(discs), safety_(safety), tol_(tol),
      point_mode_(safety <= tol), has_workspace_(has_workspace), reach_from_(reach_from < 0 ? kReachFrom : reach_from) {
    for (int k = 0; k < 4; ++k) ws_[k] = has_workspace ? workspace[k] : 0.0;
    const double s = point_mode_ ? 0.0 : safety_;
    size_t n_poly = offsets_.empty() ? 0 : offsets_.size() - 1;
    for (size_t p = 0; p < n_poly; ++p) {
        int32_t a = offsets_[p], b = offsets_[p + 1];
        for (int32_t k = a; k < b; ++k)
            edges_.push_back({vertices_[k], vertices_[k + 1 < b ? k + 1 : a], static_cast<int32_t>(p)});
    }
    // Features on a grid, each over its bounds grown by what it can forbid.
    const double grow = s + 4 * tol_ + 1e-12;
    std::vector<Box> boxes;
    boxes.reserve(edges_.size() + discs_.size());
    Box all{std::numeric_limits<double>::infinity(), std::numeric_limits<double>::infinity(),
            -std::numeric_limits<double>::infinity(), -std::numeric_limits<double>::infinity()};
    auto add = [&](Box b) {
        boxes.push_back(b);
        all = {std::min(all.x0, b.x0), std::min(all.y0, b.y0), std::max(all.x1, b.x1), std::max(all.y1, b.y1)};
    };
    for (const Edge& e : edges_)
        add({std::min(e.a.x, e.b.x) - grow, std::min(e.a.y, e.b.y) - grow, std::max(e.a.x, e.b.x) + grow,
             std::max(e.a.y, e.b.y) + grow});
    for (const Disc& d : discs_) add({d.c.x - d.r - grow, d.c.y - d.r - grow, d.c.x + d.r + grow, d.c.y + d.r + grow});
    if (boxes.empty()) all = {-1, -1, 1, 1};
    if (has_workspace_)
        all = {std::min(all.x0, ws_[0]), std::min(all.y0, ws_[1]), std::max(all.x1, ws_[2]), std::max(all.y1, ws_[3])};
    grid_ = build_grid(boxes, all, 1e-9 + 2 * grow, deadline);
    // Shapes by their own bounds, for "is this point inside an obstacle" far from its edges.
    std::vector<Box> shape_boxes;
    for (size_t p = 0; p < n_poly; ++p) {
        Box b{std::numeric_limits<double>::infinity(), std::numeric_limits<double>::infinity(),
              -std::numeric_limits<double>::infinity(), -std::numeric_limits<double>::infinity()};
        for (int32_t k = offsets_[p]; k < offsets_[p + 1]; ++k)
            b = {std::min(b.x0, vertices_[k].x), std::min(b.y0, vertices_[k].y), std::max(b.x1, vertices_[k].x),
                 std::max(b.y1, vertices_[k].y)};
        shape_boxes.push_back(b);
    }
    for (const Disc& d : discs_) shape_boxes.push_back({d.c.x - d.r, d.c.y - d.r, d.c.x + d.r, d.c.y + d.r});
    shape_grid_ = build_grid(shape_boxes, all, 1e-9, deadline);
    for (size_t p = 0; p < n_poly; ++p) {
        const Box& b = shape_boxes[p];
        V2 mid{0.5 * (b.x0 + b.x1), 0.5 * (b.y0 + b.y1)};
        double r = 0;
        for (int32_t k = offsets_[p]; k < offsets_[p + 1]; ++k) r = std::max(r, norm(vertices_[k] - mid));
        bounding_.push_back({mid, r * (1 + 1e-12)});
    }
    bounding_.insert(bounding_.end(), discs_.begin(), discs_.end());

    // Nodes: convex corners (radius s) and circle obstacles (radius r + s), unless buried inside
    // another obstacle or wholly outside the workspace.
    auto buried = [&](V2 c, int32_t own_polygon) { return inside_shape(c, own_polygon); };
    auto outside = [&](V2 c, double r) {
        return has_workspace_ && (c.x + r < ws_[0] - tol_ || c.x - r > ws_[2] + tol_ || c.y + r < ws_[1] - tol_ ||
                                  c.y - r > ws_[3] + tol_);
    };
    std::vector<Box> node_boxes;
    convex_.assign(n_poly, 1);
    for (size_t p = 0; p < n_poly; ++p) {
        int32_t a = offsets_[p], b = offsets_[p + 1], m = b - a;
        for (int32_t k = 0; k < m; ++k) {
            V2 prev = vertices_[a + (k + m - 1) % m], v = vertices_[a + k], next = vertices_[a + (k + 1) % m];
            V2 ein = unit(v - prev), eout = unit(next - v);
            double c = cross(ein, eout);
            if (c < -1e-12) convex_[p] = 0;
            if (!(c > 1e-12)) continue;  // reflex or straight: never a bend
            if (outside(v, s) || buried(v, static_cast<int32_t>(p))) continue;
            nodes_.push_back({v, s, ein, eout, std::atan2(c, dot(ein, eout)), false});
            if (deadline.expired()) throw Expired{};
        }
    }
    // A circle obstacle's node is dropped only when another disc covers it (of two equal discs,
    // the later one): its centre inside another obstacle says nothing about its rim.
    auto covered = [&](size_t k) {
        const Disc& d = discs_[k];
        const int32_t n_poly_i = static_cast<int32_t>(n_poly);
        int i0 = shape_grid_.cx(d.c.x), j0 = shape_grid_.cy(d.c.y);
        for (const int32_t* q = shape_grid_.begin(i0, j0); q != shape_grid_.end(i0, j0); ++q) {
            if (*q < n_poly_i || static_cast<size_t>(*q - n_poly_i) == k) continue;
            size_t o = static_cast<size_t>(*q - n_poly_i);
            const Disc& e = discs_[o];
            double gap = e.r - (norm(d.c - e.c) + d.r);
            if (gap > tol_ || (gap >= -tol_ && o < k && std::fabs(e.r - d.r) <= tol_)) return true;
        }
        return false;
    };
    for (size_t k = 0; k < discs_.size(); ++k) {
        const Disc& d = discs_[k];
        if (outside(d.c, d.r + s) || covered(k)) continue;
        nodes_.push_back({d.c, d.r + s, {1, 0}, {1, 0}, kTwoPi, true});
    }
    Box nb{all};
    for (const Node& nd : nodes_) {
        node_boxes.push_back({nd.c.x, nd.c.y, nd.c.x, nd.c.y});
        max_rho_ = std::max(max_rho_, nd.rho);
        nb = {std::min(nb.x0, nd.c.x), std::min(nb.y0, nd.c.y), std::max(nb.x1, nd.c.x), std::max(nb.y1, nd.c.y)};
    }
    node_grid_ = build_grid(node_boxes, nb, 1e-9, deadline);
    // Every tangent a search takes runs between two node circles and ends in the workspace.
    {
        double grow = max_rho_ + tol_ + 1e-9 * (1 + std::max(nb.x1 - nb.x0, nb.y1 - nb.y0));
        reach_box_ = {nb.x0 - grow, nb.y0 - grow, nb.x1 + grow, nb.y1 + grow};
        if (nodes_.empty()) reach_box_ = nb;
        if (has_workspace_) {
            double slack = 2 * tol_ + 1e-9 * (1 + std::max(ws_[2] - ws_[0], ws_[3] - ws_[1]));
            reach_box_ = {std::max(reach_box_.x0, ws_[0] - slack), std::max(reach_box_.y0, ws_[1] - slack),
                          std::min(reach_box_.x1, ws_[2] + slack), std::min(reach_box_.y1, ws_[3] + slack)};
        }
    }
    // By default the memo may hold 64 times the map itself, at least 1 MiB and at most 32 MiB: a
    // first query on a 1,000-obstacle map (0.6 MB) gathers some 130,000 tangents, 4 MB, and 16
    // times the map filled within a few queries (later ones then 20 % slower than with room).
    constexpr size_t kMiB = size_t{1} << 20;
    size_t budget = memo_bytes >= 0 ? static_cast<size_t>(memo_bytes) : std::clamp(64 * structure_bytes(), kMiB, 32 * kMiB);
    memo_.reset(nodes_.size(), budget);
}

bool StaticMap::inside_shape(V2 p, int32_t except, bool clear) const {
    const int32_t n_poly = static_cast<int32_t>(offsets_.empty() ? 0 : offsets_.size() - 1);
    int i = shape_grid_.cx(p.x), j = shape_grid_.cy(p.y);
    for (const int32_t* k = shape_grid_.begin(i, j); k != shape_grid_.end(i, j); ++k) {
        if (*k == except) continue;
        if (*k >= n_poly) {
            const Disc& d = discs_[*k - n_poly];
            if (norm(p - d.c) < d.r - tol_) return true;
        } else if (strictly_inside_polygon(*k, p, clear)) {
            return true;
        }
    }
    return false;
}

bool StaticMap::strictly_inside_polygon(int32_t p, V2 q, bool clear) const {
    int32_t a = offsets_[p], b = offsets_[p + 1];
    bool in = false;
    for (int32_t k = a; k < b; ++k) {
        V2 u = vertices_[k], v = vertices_[k + 1 < b ? k + 1 : a];
        if ((u.y > q.y) != (v.y > q.y)) {
            double x = u.x + (q.y - u.y) * (v.x - u.x) / (v.y - u.y);
            if (x > q.x) in = !in;
        }
    }
    if (!in || clear) return in;
    for (int32_t k = a; k < b; ++k)
        if (point_segment_distance(q, vertices_[k], vertices_[k + 1 < b ? k + 1 : a]) <= tol_) return false;
    return true;
}

// Point robot: does segment a b pass through polygon p's interior? It does when it properly
// crosses an edge, or when a piece of it between two boundary contacts lies strictly inside.
bool StaticMap::polygon_interior_hit(int32_t p, V2 a, V2 b) const {
    int32_t lo = offsets_[p], hi = offsets_[p + 1];
    double len = norm(b - a);
    double tl = tol_ * std::max(len, 1e-300);
    double cuts[64];
    int n_cuts = 0;
    std::vector<double> more;
    auto cut = [&](double t) {
        if (n_cuts < 64)
            cuts[n_cuts++] = t;
        else
            more.push_back(t);
    };
    cut(0.0), cut(1.0);
    for (int32_t k = lo; k < hi; ++k) {
        V2 u = vertices_[k], v = vertices_[k + 1 < hi ? k + 1 : lo];
        double el = norm(v - u);
        double d1 = cross(b - a, u - a), d2 = cross(b - a, v - a);
        double d3 = cross(v - u, a - u), d4 = cross(v - u, b - u);
        double te = tol_ * std::max(el, 1e-300);
        if (((d1 > tl && d2 < -tl) || (d1 < -tl && d2 > tl)) && ((d3 > te && d4 < -te) || (d3 < -te && d4 > te)))
            return true;
        if (point_segment_distance(u, a, b) <= tol_) cut(closest_parameter(u, a, b));
    }
    if (!more.empty()) {
        more.insert(more.end(), cuts, cuts + n_cuts);
        std::sort(more.begin(), more.end());
        for (size_t k = 0; k + 1 < more.size(); ++k)
            if (more[k + 1] - more[k] > 1e-12 && strictly_inside_polygon(p, a + (0.5 * (more[k] + more[k + 1])) * (b - a)))
                return true;
        return false;
    }
    std::sort(cuts, cuts + n_cuts);
    for (int k = 0; k + 1 < n_cuts; ++k)
        if (cuts[k + 1] - cuts[k] > 1e-12 && strictly_inside_polygon(p, a + (0.5 * (cuts[k] + cuts[k + 1])) * (b - a)))
            return true;
    return false;
}

bool StaticMap::feature_blocks(int32_t f, V2 a, V2 b, double thr, Scratch& scratch) const {
    if (static_cast<size_t>(f) >= edges_.size()) {
        const Disc& d = discs_[f - edges_.size()];
        double limit = point_mode_ ? d.r - tol_ : d.r + thr;
        return limit > 0 && point_segment_distance2(d.c, a, b) < limit * limit;
    }
    const Edge& e = edges_[f];
    if (!point_mode_) return thr > 0 ? segments_closer_than(a, b, e.a, e.b, thr) : segments_intersect(a, b, e.a, e.b);
    if (segment_segment_distance(a, b, e.a, e.b) > tol_) return false;
    uint32_t& mark = scratch.seen[feature_count() + e.polygon];
    if (mark == scratch.stamp) return false;
    mark = scratch.stamp;
    return polygon_interior_hit(e.polygon, a, b);
}

bool StaticMap::segment_free(V2 a, V2 b, double thr, Scratch& scratch) const {
    ++scratch.checks;
    if (!in_workspace(a) || !in_workspace(b)) return false;
    scratch.begin(feature_count() + offsets_.size());
    const size_t n_feat = feature_count();
    return walk_cells(grid_, a, b, [&](int i, int j) {
        for (const int32_t* f = grid_.begin(i, j); f != grid_.end(i, j); ++f) {
            if (scratch.seen[*f] == scratch.stamp) continue;
            scratch.seen[*f] = scratch.stamp;
            if (static_cast<size_t>(*f) < n_feat && feature_blocks(*f, a, b, thr, scratch)) return false;
        }
        return true;
    });
}

bool StaticMap::polyline_free(const std::vector<V2>& pts, double thr, Scratch& scratch) const {
    if (point_mode_ || pts.size() < 3) {  // a point robot's test marks polygons per segment
        for (size_t k = 0; k + 1 < pts.size(); ++k)
            if (!segment_free(pts[k], pts[k + 1], thr, scratch)) return false;
        return true;
    }
    double x0 = pts[0].x, y0 = pts[0].y, x1 = x0, y1 = y0;
    for (V2 p : pts) {
        if (!in_workspace(p)) return false;  // the workspace is a box: a segment is in it if its ends are
        x0 = std::min(x0, p.x), y0 = std::min(y0, p.y), x1 = std::max(x1, p.x), y1 = std::max(y1, p.y);
    }
    // A feature that comes within thr of a segment is held by a cell the segment crosses (cells
    // hold features over their bounds grown by more than thr), so by a cell of the box.
    scratch.begin(feature_count() + offsets_.size());
    scratch.near.clear();
    const size_t n_feat = feature_count();
    // Only features whose box, grown by thr, meets the polyline's box can come within thr of it
    // (a circumscribed arc's box is much smaller than a cell).
    const double gx0 = x0 - thr, gy0 = y0 - thr, gx1 = x1 + thr, gy1 = y1 + thr;
    auto meets = [&](int32_t f) {
        if (static_cast<size_t>(f) >= edges_.size()) {
            const Disc& d = discs_[f - edges_.size()];
            return d.c.x + d.r >= gx0 && d.c.x - d.r <= gx1 && d.c.y + d.r >= gy0 && d.c.y - d.r <= gy1;
        }
        const Edge& e = edges_[f];
        return std::max(e.a.x, e.b.x) >= gx0 && std::min(e.a.x, e.b.x) <= gx1 && std::max(e.a.y, e.b.y) >= gy0 &&
               std::min(e.a.y, e.b.y) <= gy1;
    };
    for (int j = grid_.cy(y0); j <= grid_.cy(y1); ++j)
        for (int i = grid_.cx(x0); i <= grid_.cx(x1); ++i)
            for (const int32_t* f = grid_.begin(i, j); f != grid_.end(i, j); ++f) {
                if (scratch.seen[*f] == scratch.stamp) continue;
                scratch.seen[*f] = scratch.stamp;
                if (static_cast<size_t>(*f) < n_feat && meets(*f)) scratch.near.push_back(*f);
            }
    for (size_t k = 0; k + 1 < pts.size(); ++k) {
        ++scratch.checks;
        for (int32_t f : scratch.near)
            if (feature_blocks(f, pts[k], pts[k + 1], thr, scratch)) return false;
    }
    return true;
}

bool StaticMap::arc_free(const Arc& arc, Scratch& scratch) const {
    if (arc.sweep <= 0 || arc.r <= 0) return true;
    if (point_mode_) {  // a circle obstacle's boundary: test the polyline that will be emitted
        std::vector<V2> pts;
        circumscribe(arc, kArcStep, pts);
        for (size_t k = 0; k + 1 < pts.size(); ++k)
            if (!segment_free(pts[k], pts[k + 1], 0.0, scratch)) return false;
        return true;
    }
    double x0, y0, x1, y1;
    arc.bounds(x0, y0, x1, y1);
    if (has_workspace_ && (x0 < ws_[0] - tol_ || x1 > ws_[2] + tol_ || y0 < ws_[1] - tol_ || y1 > ws_[3] + tol_))
        return false;
    scratch.begin(feature_count() + offsets_.size());
    const double thr = need();
    // Every point of the arc lies within r of its centre, so a feature at least r + thr from the
    // centre keeps thr from the arc: most features are settled without the arc's trigonometry.
    const double reach = arc.r + thr;
    for (int j = grid_.cy(y0); j <= grid_.cy(y1); ++j)
        for (int i = grid_.cx(x0); i <= grid_.cx(x1); ++i)
            for (const int32_t* f = grid_.begin(i, j); f != grid_.end(i, j); ++f) {
                if (scratch.seen[*f] == scratch.stamp) continue;
                scratch.seen[*f] = scratch.stamp;
                if (static_cast<size_t>(*f) >= edges_.size()) {
                    const Disc& d = discs_[*f - edges_.size()];
                    V2 dc = d.c - arc.c;
                    if (dot(dc, dc) >= (reach + d.r) * (reach + d.r)) continue;
                    if (arc.distance(d.c) < d.r + thr) return false;
                } else {
                    const Edge& e = edges_[*f];
                    if (point_segment_distance2(arc.c, e.a, e.b) >= reach * reach) continue;
                    if (arc.distance(e.a, e.b) < thr) return false;
                }
            }
    return true;
}

// How far a tangent leaving node v's circle (centre c, radius rho) wrapped sigma can run free.
//
// Such a tangent, leaving in direction u, lies on the ray that starts at the circle's point
// c - k left(u) (k = sigma rho) and runs along u: on the line cross(u, x - c) = -k, at distance
// dot(u, x - c) along it. Two things bound it, for every u in a sector at once:
// - the map: it ends on a node circle in the workspace, so within `reach_box_`, which a ray
//   leaves after a distance the sector's extreme directions bound (and a corner's leave within
//   its cone: none through the sectors outside);
// - an obstacle that every ray of the sector passes through: a tangent longer than the farthest
//   such passage is blocked. block_rays() says when that holds for a sector from the two rays
//   along its edges alone.
// Such an obstacle crosses both edge rays, so the obstacles looked at are those in the cells of
// the shape grid each edge ray of the cone crosses, walked outwards until both its sectors are
// bounded nearer than the walk (or `within`: a later call walks on from there). A point robot's map keeps the
// map's bound alone (its blocking is by interiors, to the tolerance).
void StaticMap::reach(int32_t v, int sigma, double within, Reach& out, Scratch& scratch) const {
    constexpr int K = Reach::kSectors;
    const Node& nd = nodes_[v];
    const V2 c = nd.c;
    const double rho = nd.rho, k = sigma * rho;
    const V2* e = Reach::Sector::edges();
    if (out.walked < 0) {
        const Box& B = reach_box_;
        for (int s = 0; s < K; ++s) {
            // A ray starts within rho of c; along u it is past x = B.x1 once t u.x > B.x1 - c.x + rho,
            // and u.x is at least the smaller of its values at the sector's edges when both are positive.
            V2 a = e[s], b = e[s + 1];
            double t = std::numeric_limits<double>::infinity();
            double lo = std::min(a.x, b.x), hi = std::max(a.x, b.x);
            if (lo > 0) t = std::min(t, (B.x1 - c.x + rho) / lo);
            if (hi < 0) t = std::min(t, (c.x + rho - B.x0) / -hi);
            lo = std::min(a.y, b.y), hi = std::max(a.y, b.y);
            if (lo > 0) t = std::min(t, (B.y1 - c.y + rho) / lo);
            if (hi < 0) t = std::min(t, (c.y + rho - B.y0) / -hi);
            out.d[s] = t;
        }
        // A corner's tangents leave within its cone (sigma times the turn from ein to eout): none
        // leaves through a sector wholly outside it.
        if (!nd.full) {
            constexpr double w = kTwoPi / K, margin = 1e-6;
            V2 from = static_cast<double>(sigma) * nd.ein;
            double a0 = std::atan2(from.y, from.x) + M_PI;
            int s0 = static_cast<int>(std::floor((a0 - margin) / w));
            int s1 = static_cast<int>(std::floor((a0 + nd.turn + margin) / w));
            if (s1 - s0 + 1 < K) {
                bool in[K] = {};
                for (int s2 = s0; s2 <= s1; ++s2) in[(s2 % K + K) % K] = true;
                for (int s2 = 0; s2 < K; ++s2)
                    if (!in[s2]) out.d[s2] = 0;
            }
        }
        out.longest = *std::max_element(out.d, out.d + K);
        out.walked = point_mode_ || shape_grid_.items.empty() ? std::numeric_limits<double>::infinity() : 0.0;
    }
    if (!(within > out.walked)) return;
    const Grid& g = shape_grid_;
    scratch.begin(feature_count() + offsets_.size(), static_cast<size_t>(g.nx) * g.ny);
    const double inf = std::numeric_limits<double>::infinity();
    for (int j = 0; j < K; ++j) {
        // Edge ray j bounds sectors j - 1 and j; its cells from the start, a cell's shapes
        // looked at unless an earlier call walked past its entry.
        const V2 u = e[j], a = c - k * left(u);
        int i = g.cx(a.x), jj = g.cy(a.y);
        int si = u.x > 0 ? 1 : (u.x < 0 ? -1 : 0), sj = u.y > 0 ? 1 : (u.y < 0 ? -1 : 0);
        double tdx = si ? g.cell / std::fabs(u.x) : inf, tdy = sj ? g.cell / std::fabs(u.y) : inf;
        double tx = si ? (g.x0 + (i + (si > 0)) * g.cell - a.x) / u.x : inf;
        double ty = sj ? (g.y0 + (jj + (sj > 0)) * g.cell - a.y) / u.y : inf;
        double entry = 0;
        double& d0 = out.d[(j + K - 1) % K];
        double& d1 = out.d[j];
        if (!(std::max(d0, d1) > 0)) continue;  // both sectors outside the corner's cone
        for (int guard = g.nx + g.ny + 4; guard > 0; --guard) {
            // A shape the ray meets past `entry` reaches at least entry - rho from c.
            if (entry > within || entry - rho > std::max(d0, d1)) break;
            uint32_t& cell = scratch.seen_cell[static_cast<size_t>(jj) * g.nx + i];
            if (entry >= out.walked && cell != scratch.stamp) {
                cell = scratch.stamp;
                for (const int32_t* q = g.begin(i, jj); q != g.end(i, jj); ++q) {
                    if (scratch.seen[*q] == scratch.stamp) continue;
                    scratch.seen[*q] = scratch.stamp;
                    block_rays(*q, c, k, out);
                }
            }
            if (tx < ty) {
                entry = tx, i += si, tx += tdx;
            } else {
                entry = ty, jj += sj, ty += tdy;
            }
            if (i < 0 || jj < 0 || i >= g.nx || jj >= g.ny) break;
        }
    }
    out.walked = within;
    out.longest = *std::max_element(out.d, out.d + K);
}

// The sectors whose every ray (the tangents' rays of reach(): the line cross(u, x - c) = -k,
// ahead of dot(u, x - c) = 0) passes through shape q, found as an interval of directions.
//
// A point A ahead of c is on the ray of direction u(A) = cos t a + sin t left(a), a = A / |A|,
// sin t = k / |A|; its signed offset from the ray's line, cross(u, A) + k, falls as u turns
// counter-clockwise while A stays ahead. So for a convex set wholly ahead, the rays between
// the extreme u of its points pass through its interior, at most as far along as its farthest
// point:
// - a disc grown by the clearance (forbidden within r + need of its centre Q): its extreme rays
//   are those at offset -+(r + need) from Q (less the tolerance);
// - a convex polygon: the extreme u of its vertices (the rays in between have vertices strictly
//   on both sides);
// - any other polygon: each of its edges, a segment.
// `far` bounds how far along the passage is; a sector is blocked when its two edge directions
// lie strictly inside the interval. Shapes of many vertices are left out (a looser bound only).
void StaticMap::block_rays(int32_t q, V2 c, double k, Reach& out) const {
    constexpr int K = Reach::kSectors;
    constexpr int32_t kMaxVertices = 64;
    constexpr double w = kTwoPi / K, margin = 1e-10;
    const int32_t n_poly = static_cast<int32_t>(offsets_.empty() ? 0 : offsets_.size() - 1);
    // The ray through A at signed offset `off` from it (cross(u, A) + k = off), ahead; false
    // when there is none.
    auto ray_at = [k](V2 A, double off, V2& u) {
        double L = norm(A), st = (k - off) / L;
        if (!(L > 0) || !(std::fabs(st) < 1)) return false;
        double ct = std::sqrt(1 - st * st);
        V2 a{A.x / L, A.y / L};
        u = ct * a + st * left(a);
        return true;
    };
    // Blocks the sectors strictly inside the turn from lo counter-clockwise to hi (< half a turn).
    auto block = [&](V2 lo, V2 hi, double far) {
        double span = std::atan2(cross(lo, hi), dot(lo, hi));
        if (!(span > 2 * margin)) return;
        double from = std::atan2(lo.y, lo.x) + M_PI + margin, to = from + span - 2 * margin;
        int s0 = static_cast<int>(std::ceil(from / w)), s1 = static_cast<int>(std::floor(to / w)) - 1;
        for (int s = s0; s <= s1; ++s) {
            double& d = out.d[s % K];
            d = std::min(d, far);
        }
    };
    // The directions whose rays pass within R of the shape's bounding circle (centre M) span
    // asin((k + R) / L) - asin((k - R) / L), L = |M - c|: at most 2 R / (L cos) with cos the
    // cosine at the larger |sine|. A shape too small to cover one sector from here blocks none.
    {
        const Disc& b = bounding_[q];
        V2 Q = b.c - c;
        double L2 = dot(Q, Q), R = b.r + need();
        double big = std::fabs(k) + R;
        if (big * big < L2) {
            double cos2 = 1 - big * big / L2;  // the squared cosine at the larger |sine|
            if (4 * R * R < w * w * L2 * cos2) return;
            // Its rays are within asin(big / L) <= big / L * pi / 2 of its direction, and it can
            // only lower a sector to at least L - R: when every sector there is already that
            // low (behind a nearer shape), it changes nothing.
            double L = std::sqrt(L2), half = big / L * (0.5 * M_PI) + 1e-9;
            double mid = std::atan2(Q.y, Q.x) + M_PI, floor_far = L - R;
            int s0 = static_cast<int>(std::floor((mid - half) / w)), s1 = static_cast<int>(std::floor((mid + half) / w));
            bool open = false;
            for (int s = s0; s <= s1 && !open; ++s) open = out.d[(s % K + K) % K] > floor_far;
            if (!open) return;
        }
    }
    if (q >= n_poly) {
        const Disc& d = discs_[q - n_poly];
        double R = d.r + need() - tol_;
        V2 Q = d.c - c, lo, hi;
        if (!(R > 0) || !ray_at(Q, R, lo) || !ray_at(Q, -R, hi)) return;
        block(lo, hi, norm(Q));
        return;
    }
    const int32_t a = offsets_[q], n = offsets_[q + 1] - a;
    if (n > kMaxVertices) return;
    const double m = tol_;
    V2 u[kMaxVertices], A[kMaxVertices];
    double far = 0;
    for (int32_t i = 0; i < n; ++i) {
        A[i] = vertices_[a + i] - c;
        if (!ray_at(A[i], 0.0, u[i])) return;  // c on or near a vertex: its own obstacle
        far = std::max(far, norm(A[i]));
    }
    // Is every point in the turn from lo to hi ahead for every ray between them?
    auto ahead = [&](V2 lo, V2 hi, int32_t i0, int32_t i1) {
        for (int32_t i = i0; i < i1; ++i)
            if (!(dot(lo, A[i % n]) > m) || !(dot(hi, A[i % n]) > m)) return false;
        return cross(lo, hi) > 0;
    };
    if (convex_[q]) {
        int32_t lo = 0, hi = 0;
        for (int32_t i = 1; i < n; ++i) {
            if (cross(u[lo], u[i]) < 0) lo = i;
            if (cross(u[hi], u[i]) > 0) hi = i;
        }
        for (int32_t i = 0; i < n; ++i)  // the scan is an order only within half a turn
            if (cross(u[lo], u[i]) < 0 || cross(u[i], u[hi]) < 0) return;
        if (ahead(u[lo], u[hi], 0, n)) block(u[lo], u[hi], far);
        return;
    }
    for (int32_t i = 0; i < n; ++i) {
        int32_t j = i + 1 < n ? i + 1 : 0;
        V2 lo = u[i], hi = u[j];
        if (cross(lo, hi) < 0) std::swap(lo, hi);
        if (ahead(lo, hi, i, i + 2)) block(lo, hi, std::max(norm(A[i]), norm(A[j])));
    }
}

double StaticMap::boundary_distance(V2 p, double cap, Scratch& scratch) const {
    scratch.begin(feature_count() + offsets_.size());
    double best = cap;
    for (int j = grid_.cy(p.y - cap); j <= grid_.cy(p.y + cap); ++j)
        for (int i = grid_.cx(p.x - cap); i <= grid_.cx(p.x + cap); ++i)
            for (const int32_t* f = grid_.begin(i, j); f != grid_.end(i, j); ++f) {
                if (scratch.seen[*f] == scratch.stamp) continue;
                scratch.seen[*f] = scratch.stamp;
                if (static_cast<size_t>(*f) >= edges_.size()) {
                    const Disc& d = discs_[*f - edges_.size()];
                    best = std::min(best, std::max(norm(p - d.c) - d.r, 0.0));
                } else {
                    const Edge& e = edges_[*f];
                    best = std::min(best, point_segment_distance(p, e.a, e.b));
                }
            }
    return best;
}

// Every edge within the cap of p was measured and the others are farther, so when the nearest
// (`boundary`) is beyond the tolerance, p is not near any polygon's boundary and crossings decide.
double StaticMap::clearance_from(V2 p, double boundary) const {
    return inside_shape(p, -1, boundary > tol_) ? 0.0 : boundary;
}

double StaticMap::clearance(V2 p, double cap, Scratch& scratch) const {
    return clearance_from(p, boundary_distance(p, cap, scratch));
}

bool StaticMap::point_free(V2 p, Scratch& scratch) const {
    if (!in_workspace(p)) return false;
    if (point_mode_) return !inside_shape(p, -1);
    double boundary = boundary_distance(p, safety_, scratch);
    if (boundary < need()) return false;  // a nearer boundary decides alone
    return clearance_from(p, boundary) >= need();
}

}  // namespace detour
