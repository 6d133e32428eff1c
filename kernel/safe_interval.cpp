// The safe-interval search over the visibility graph (see safe_interval.hpp).
#include "safe_interval.hpp"

#include <algorithm>
#include <cmath>
#include <queue>
#include <tuple>
#include <unordered_map>

namespace detour {

namespace {

// Side-step points offered to each expansion: the nearest ones (offering all would build a chain
// per side-step point at every expansion). Twelve and four were too few: the random scenes of
// tests/planner/test_timed_reference.py found plans up to 3x later than a brute-force reference,
// and a false no_path, round concave movers whose many regions give many near corners.
constexpr size_t kExtraNeighbours = 32;
constexpr size_t kTrailNeighbours = 12;
// Side-step points closer than this fraction of the safety distance to one already in the graph
// are not added (see Graph): on the shared and generated scenes this drops up to half of them
// with the same arrivals, and the nearest neighbours offered are no longer crowded by copies.
constexpr double kMergeFraction = 0.05;
// Standing points per cell of the grid a vertex's neighbours are found on (see neighbour()): with
// build_grid's own cells (about two points each) a paper-10 fleet's searches took 63.1 M
// instructions against the full scan's 61.1 M, with 16 per cell 61.1 M and with 48 61.2 M; the
// 50-robot fleet on scale-1000 was 16-21 % faster than the full scan with any of the three.
constexpr double kStaticPerCell = 16;

uint64_t key(int32_t a, int32_t b) { return (static_cast<uint64_t>(static_cast<uint32_t>(a)) << 32) | static_cast<uint32_t>(b); }

class Graph {
  public:
    Graph(const StaticMap& map, const StandingPoints& standing, const Movers& movers, const TimedSearchInput& in,
          Deadline& deadline)
        : map_(map), standing_(standing), movers_(movers), tol_(in.tol) {
        pts_ = {in.start, in.goal};
        pts_.insert(pts_.end(), standing.p.begin(), standing.p.end());
        n_static_ = standing.p.size();
        // Side-step and trail points come from the corners of movers' bounds at many instants,
        // so many nearly coincide; a point closer than `merge` to one already kept would add a
        // vertex (and a chain per neighbour) for waiting at practically the same place.
        const double merge = std::max(10 * in.tol, kMergeFraction * map.safety());
        std::unordered_map<uint64_t, std::vector<int32_t>> cells;
        auto add = [&](V2 q) {
            double fx = std::floor(q.x / merge), fy = std::floor(q.y / merge);
            // Cells are hashed from 32-bit indices: a point beyond that many cells (or not finite)
            // is kept unmerged rather than dropped.
            bool hashed = std::fabs(fx) < 1e9 && std::fabs(fy) < 1e9;
            int64_t cx = hashed ? static_cast<int64_t>(fx) : 0, cy = hashed ? static_cast<int64_t>(fy) : 0;
            auto cell = [](int64_t x, int64_t y) { return (static_cast<uint64_t>(x) << 32) ^ static_cast<uint32_t>(y); };
            for (int64_t dx = -1; hashed && dx <= 1; ++dx)
                for (int64_t dy = -1; dy <= 1; ++dy) {
                    auto hit = cells.find(cell(cx + dx, cy + dy));
                    if (hit == cells.end()) continue;
                    for (int32_t v : hit->second)
                        if (norm(pts_[v] - q) < merge) return;
                }
            if (!map.point_free(q, scratch_)) return;
            if (hashed) cells[cell(cx, cy)].push_back(static_cast<int32_t>(pts_.size()));
            pts_.push_back(q);
        };
        for (V2 q : in.extra) add(q);
        n_extra_ = pts_.size() - 2 - n_static_;
        for (V2 q : in.trail) add(q);
        size_t n = pts_.size();
        static_grid_ = point_grid(2, 2 + n_static_, deadline, kStaticPerCell);
        extra_grid_ = point_grid(2 + n_static_, 2 + n_static_ + n_extra_, deadline);
        trail_grid_ = point_grid(2 + n_static_ + n_extra_, n, deadline);
        nbrs_.resize(n);
        done_.assign(n, 0);
        thr_.assign(n, -1.0);
        safe_.resize(n);
        safe_done_.assign(n, 0);
    }

    ChainScratch chain_scratch;  // the search's buffers for standing_safe, build_chain and search_chain

    size_t size() const { return pts_.size(); }
    V2 at(int32_t i) const { return pts_[i]; }

    const std::vector<SafeInterval>& safe(int32_t i) {
        if (!safe_done_[i]) safe_[i] = standing_safe(movers_, pts_[i], 0.0, chain_scratch), safe_done_[i] = 1;
        return safe_[i];
    }

    // Candidate successors of vertex i: the standing points a segment from i is tangent to (at
    // both ends when i is one itself), the goal and the nearest side-step points. Whether the
    // segment is free of static obstacles is asked only when the search gets to it (free()).
    // i's neighbour at `pos` in the order of their edges' keys less the departure (|p - q| +
    // |q - goal|, ties by index), or -1 past the last: a state offers them one at a time behind a
    // cursor instead of pushing them all, and reads few, so they are found and sorted only as far
    // as read. The goal and side-step points wait in a min-heap from the start; the standing
    // points join it cell by cell of a grid, the cells taken in the order of a lower bound of
    // their points' keys (an ellipse round i and the goal grows), so that a key comes out of the
    // heap only when no cell not taken yet can hold a smaller one. On a 1,000-obstacle map a
    // vertex has some 8,000 standing points to test, and an expansion reads a handful.
    int32_t neighbour(int32_t i, int32_t pos, Deadline& deadline) {
        Neighbours& nb = neighbours(i);
        auto later = std::greater<std::pair<double, int32_t>>();
        while (static_cast<int32_t>(nb.sorted.size()) <= pos) {
            double top = nb.rest.empty() ? kInf : nb.rest.front().first;
            while (!nb.cells.empty() && nb.cells.front().first <= top) {
                if (deadline.expired()) throw Expired{};
                std::pop_heap(nb.cells.begin(), nb.cells.end(), later);
                int32_t c = nb.cells.back().second;
                nb.cells.pop_back();
                take_cell(i, c, nb);
                top = nb.rest.empty() ? kInf : nb.rest.front().first;
            }
            if (nb.rest.empty()) break;
            std::pop_heap(nb.rest.begin(), nb.rest.end(), later);
            nb.sorted.push_back(nb.rest.back().second);
            nb.rest.pop_back();
        }
        return pos < static_cast<int32_t>(nb.sorted.size()) ? nb.sorted[pos] : -1;
    }

    struct Neighbours {
        std::vector<int32_t> sorted;
        std::vector<std::pair<double, int32_t>> rest;   // found, not read yet: a min-heap by key
        std::vector<std::pair<double, int32_t>> cells;  // static_grid_ cells to take: a min-heap by bound
        std::vector<uint64_t> queued;                   // by cell: queued or taken (bits)
    };

    Neighbours& neighbours(int32_t i) {
        Neighbours& nb = nbrs_[i];
        if (done_[i]) return nb;
        thread_local std::vector<int32_t> found;
        std::vector<int32_t>& out = found;
        out.clear();
        if (i != 1) out.push_back(1);
        nearest(i, extra_grid_, static_cast<int32_t>(2 + n_static_), kExtraNeighbours, out);
        nearest(i, trail_grid_, static_cast<int32_t>(2 + n_static_ + n_extra_), kTrailNeighbours, out);
        std::vector<std::pair<double, int32_t>>& keyed = nb.rest;
        keyed.reserve(out.size());
        for (int32_t v : out) keyed.push_back({edge_key(i, v), v});
        std::make_heap(keyed.begin(), keyed.end(), std::greater<std::pair<double, int32_t>>());
        const Grid& g = static_grid_;
        if (!g.items.empty()) {
            nb.queued.assign((static_cast<size_t>(g.nx) * g.ny + 63) / 64, 0);
            seed_cells(i, nb);
        }
        done_[i] = 1;
        return nb;
    }

    // Queues the first cells for vertex i: ones that hold the grid's point of least key. A key
    // |p - q| + |q - goal| is least on the segment from p to the goal, so that is p's cell when p
    // is on the grid, else the cell where the segment enters it; when the segment misses the
    // grid the least is on its edge, and every cell along the edge is queued.
    void seed_cells(int32_t i, Neighbours& nb) const {
        const Grid& g = static_grid_;
        V2 p = pts_[i], q = pts_[1];
        double x1 = g.x0 + g.nx * g.cell, y1 = g.y0 + g.ny * g.cell;
        if (p.x >= g.x0 && p.x <= x1 && p.y >= g.y0 && p.y <= y1) return queue_cell(i, g.cx(p.x), g.cy(p.y), nb);
        // Liang-Barsky: the least s in [0, 1] with p + s (q - p) on the grid, if any.
        double lo = 0, hi = 1;
        V2 d = q - p;
        const double start[2] = {p.x, p.y}, dir[2] = {d.x, d.y}, low[2] = {g.x0, g.y0}, high[2] = {x1, y1};
        for (int k = 0; k < 2 && lo <= hi; ++k) {
            if (dir[k] == 0) {
                if (start[k] < low[k] || start[k] > high[k]) hi = -1;
                continue;
            }
            double a = (low[k] - start[k]) / dir[k], b = (high[k] - start[k]) / dir[k];
            lo = std::max(lo, std::min(a, b)), hi = std::min(hi, std::max(a, b));
        }
        if (lo <= hi) {
            V2 e = p + lo * d;
            return queue_cell(i, g.cx(e.x), g.cy(e.y), nb);
        }
        for (int a = 0; a < g.nx; ++a) queue_cell(i, a, 0, nb), queue_cell(i, a, g.ny - 1, nb);
        for (int b = 0; b < g.ny; ++b) queue_cell(i, 0, b, nb), queue_cell(i, g.nx - 1, b, nb);
    }

    // |p_i - p_v| + |p_v - goal|: the order in which i's neighbours are offered.
    double edge_key(int32_t i, int32_t v) const { return norm(pts_[v] - pts_[i]) + norm(pts_[v] - pts_[1]); }

    // Queues cell (ci, cj) of static_grid_ for vertex i behind a lower bound of its points' keys:
    // the distances from i and from the goal to the cell's box, which is padded so that a point
    // the grid clamped into a border cell, or rounding, never falls outside it.
    void queue_cell(int32_t i, int ci, int cj, Neighbours& nb) const {
        const Grid& g = static_grid_;
        size_t c = static_cast<size_t>(cj) * g.nx + ci;
        if (nb.queued[c / 64] >> (c % 64) & 1) return;
        nb.queued[c / 64] |= uint64_t{1} << (c % 64);
        double pad = 1e-6 * g.cell + 1e-12 * (std::fabs(g.x0) + std::fabs(g.y0));
        Box box{g.x0 + ci * g.cell - pad, g.y0 + cj * g.cell - pad, g.x0 + (ci + 1) * g.cell + pad,
                g.y0 + (cj + 1) * g.cell + pad};
        auto to_box = [&](V2 q) {
            double dx = std::max({box.x0 - q.x, 0.0, q.x - box.x1}), dy = std::max({box.y0 - q.y, 0.0, q.y - box.y1});
            return std::sqrt(dx * dx + dy * dy);
        };
        double bound = (to_box(pts_[i]) + to_box(pts_[1])) * (1 - 1e-12);
        nb.cells.push_back({bound, static_cast<int32_t>(c)});
        std::push_heap(nb.cells.begin(), nb.cells.end(), std::greater<std::pair<double, int32_t>>());
    }

    // Puts cell c's standing points that i's segment is tangent to (tangent()) in i's heap, and
    // queues the cell's eight neighbours: the cells a growing ellipse meets are connected, so
    // every cell is queued before its bound can come up.
    void take_cell(int32_t i, int32_t c, Neighbours& nb) const {
        const Grid& g = static_grid_;
        int ci = c % g.nx, cj = c / g.nx;
        for (const int32_t* it = g.begin(ci, cj); it != g.end(ci, cj); ++it) {
            int32_t v = 2 + *it;
            if (v != i && tangent(i, v)) {
                nb.rest.push_back({edge_key(i, v), v});
                std::push_heap(nb.rest.begin(), nb.rest.end(), std::greater<std::pair<double, int32_t>>());
            }
        }
        for (int dj = -1; dj <= 1; ++dj)
            for (int di = -1; di <= 1; ++di) {
                int a = ci + di, b = cj + dj;
                if ((di || dj) && a >= 0 && a < g.nx && b >= 0 && b < g.ny) queue_cell(i, a, b, nb);
            }
    }

    // The points [from, to) on a grid like the map's (items are indices from `from`), or with
    // cells of about `per_cell` points.
    Grid point_grid(size_t from, size_t to, Deadline& deadline, double per_cell = 0) const {
        std::vector<Box> boxes;
        Box all{kInf, kInf, -kInf, -kInf};
        for (size_t v = from; v < to; ++v) {
            V2 q = pts_[v];
            boxes.push_back({q.x, q.y, q.x, q.y});
            all = {std::min(all.x0, q.x), std::min(all.y0, q.y), std::max(all.x1, q.x), std::max(all.y1, q.y)};
        }
        if (boxes.empty()) all = {0, 0, 0, 0};
        double cell = std::sqrt(std::max(all.x1 - all.x0, 1e-9) * std::max(all.y1 - all.y0, 1e-9) * per_cell /
                                static_cast<double>(std::max<size_t>(boxes.size(), 1)));
        return build_grid(boxes, all, std::max(cell, 1e-9), deadline);
    }

    // The `count` points of grid g (vertices from + its items) nearest to vertex i (i aside; ties
    // by index), appended to `out`: rings of cells round i's cell, until the next ring cannot hold
    // a nearer one.
    void nearest(int32_t i, const Grid& g, int32_t from, size_t count, std::vector<int32_t>& out) const {
        if (g.items.empty()) return;
        // Insertion into a short sorted list: count is a few dozen.
        std::pair<double, int32_t> best[kExtraNeighbours > kTrailNeighbours ? kExtraNeighbours : kTrailNeighbours];
        count = std::min(count, sizeof(best) / sizeof(best[0]));
        size_t kept = 0;
        V2 p = pts_[i];
        auto visit = [&](int ci, int cj) {
            for (const int32_t* it = g.begin(ci, cj); it != g.end(ci, cj); ++it) {
                int32_t v = from + *it;
                if (v == i) continue;
                V2 d = pts_[v] - p;
                std::pair<double, int32_t> x{dot(d, d), v};
                if (kept == count && !(x < best[kept - 1])) continue;
                size_t k = kept < count ? kept++ : kept - 1;
                for (; k > 0 && x < best[k - 1]; --k) best[k] = best[k - 1];
                best[k] = x;
            }
        };
        // Rings count from p's cell (clamped to the grid when p lies outside it): a ring-r cell
        // is r cells from it along one axis, so at least r - 1 cells from p.
        int i0 = g.cx(p.x), j0 = g.cy(p.y);
        int rings = std::max(g.nx, g.ny);
        for (int r = 0; r <= rings; ++r) {
            if (kept == count && r >= 2) {
                double reach = (r - 1) * g.cell;
                if (reach * reach > best[kept - 1].first) break;
            }
            g.for_ring(i0, j0, r, visit);
        }
        for (size_t k = 0; k < kept; ++k) out.push_back(best[k].second);
    }

    // Is the segment from vertex i to vertex j free of the static obstacles?
    bool free(int32_t i, int32_t j) {
        return map_.segment_free(pts_[i], pts_[j], std::min(thr(i), thr(j)), scratch_);
    }

  private:
    bool is_static(int32_t i) const { return i >= 2 && static_cast<size_t>(i) < 2 + n_static_; }

    // The clearance a segment from vertex i must keep: the map's, or less where i itself touches
    // an obstacle (within the tolerance) and may leave it along a segment that keeps its own.
    double thr(int32_t i) {
        if (thr_[i] < 0) {
            double need = map_.need();
            thr_[i] = map_.point_mode() || is_static(i)
                          ? need
                          : std::max(0.0, std::min(need, map_.clearance(pts_[i], map_.safety(), scratch_) - tol_));
        }
        return thr_[i];
    }

    // Is the line from vertex i to standing point v tangent to v's polygon at v, and to i's at i
    // when i is a standing point itself: both of the polygon's sides there on one side of the
    // line, within the tolerance? A vertex whose sides are (0, 0) passes its own half of the
    // test, as every vertex that is not a standing point must; a point on i itself fails.
    bool tangent(int32_t i, int32_t v) const {
        V2 ai{0, 0}, bi{0, 0};
        if (is_static(i)) ai = standing_.ein[i - 2], bi = standing_.eout[i - 2];
        V2 ev = standing_.ein[v - 2], fv = standing_.eout[v - 2];
        double dx = pts_[v].x - pts_[i].x, dy = pts_[v].y - pts_[i].y;
        double tl = tol_ * std::sqrt(dx * dx + dy * dy);
        double c1 = ev.x * dy - ev.y * dx, c2 = dx * fv.y - dy * fv.x;  // cross(ein, d), cross(d, eout)
        double c3 = ai.x * dy - ai.y * dx, c4 = dx * bi.y - dy * bi.x;
        bool there = (c1 >= -tl && c2 >= -tl) || (c1 <= tl && c2 <= tl);
        bool here = (c3 >= -tl && c4 >= -tl) || (c3 <= tl && c4 <= tl);
        return there && here && tl > 0;
    }

    const StaticMap& map_;
    const StandingPoints& standing_;
    const Movers& movers_;
    double tol_;
    std::vector<V2> pts_;
    size_t n_static_, n_extra_ = 0;
    Grid static_grid_;              // standing points, for neighbour()
    Grid extra_grid_, trail_grid_;  // side-step and trail points, for nearest()
    std::vector<Neighbours> nbrs_;
    std::vector<uint8_t> done_;
    std::vector<double> thr_;
    std::vector<std::vector<SafeInterval>> safe_;
    std::vector<uint8_t> safe_done_;
    Scratch scratch_;
};

struct Parent {
    uint64_t prev;  // key(vertex, interval) of the state before
    int32_t chain, search, label;
};

struct State {
    double best = kInf;
    Parent parent{};
    bool closed = false;
};

}  // namespace

StandingPoints standing_points(const StaticMap& map, double step) {
    StandingPoints out;
    Scratch scratch;
    auto keep = [&](V2 p, V2 ein, V2 eout) {
        if (map.point_free(p, scratch)) out.p.push_back(p), out.ein.push_back(ein), out.eout.push_back(eout);
    };
    for (const Node& nd : map.nodes())
        if (nd.rho == 0) keep(nd.c, nd.ein, nd.eout);
    for (const Node& nd : map.nodes()) {
        if (nd.rho == 0) continue;
        double width = nd.full ? kTwoPi : nd.turn;
        double steps = std::max(1.0, std::ceil(width / step - 1e-12));
        double delta = width / steps, half = 0.5 * delta;
        // The arc starts at the outward normal of the incoming edge (its right-hand normal); the
        // polyline's corners lie a little beyond the circle, so that standing there is free.
        double start = nd.full ? 0.0 : std::atan2(-nd.ein.x, nd.ein.y);
        double far = nd.rho / std::cos(half) * (1 + 1e-9) + 1e-12;
        for (double j = 0; j < steps; ++j) {
            double angle = start + (j + 0.5) * delta;
            keep({nd.c.x + far * std::cos(angle), nd.c.y + far * std::sin(angle)},
                 {-std::sin(angle - half), std::cos(angle - half)}, {-std::sin(angle + half), std::cos(angle + half)});
        }
    }
    return out;
}

TimedSearchResult timed_search(const StaticMap& map, const StandingPoints& standing, const Movers& movers,
                               const TimedSearchInput& in, Deadline& deadline) {
    TimedSearchResult res;
    try {
        Graph g(map, standing, movers, in, deadline);
        res.graph_vertices = g.size();
        auto h = [&](int32_t i) { return norm(g.at(i) - in.goal) / in.speed; };
        const auto& s0 = g.safe(0);
        int32_t k0 = -1;
        for (size_t k = 0; k < s0.size(); ++k)
            if (s0[k].lo <= 0.0 && 0.0 <= s0[k].hi) {
                k0 = static_cast<int32_t>(k);
                break;
            }
        if (k0 < 0) {
            res.status = TimedSearchResult::start_blocked;
            return res;
        }
        // The chains and their searches live to the end of the search, in one arena (timing.hpp);
        // declared first, it goes last.
        std::pmr::monotonic_buffer_resource arena(64 * 1024);
        ChainScratch& scratch = g.chain_scratch;
        std::vector<Chain> chains;
        std::unordered_map<uint64_t, int32_t> chain_of;  // edge (i, j): its chain, or -1 if a static obstacle cuts it
        chain_of.reserve(1024);
        // The chain searches states point to; the last is the one being filled next, whose
        // storage is reused for the next edge unless a state keeps it.
        std::vector<ChainSearch> searches;
        searches.emplace_back(ChainSearch::allocator_type(&arena));
        // Per state (vertex i, safe interval k): its earliest arrival found, how, and whether it
        // was expanded; a vertex's row is made when the search first reaches it.
        std::vector<std::vector<State>> states(g.size());
        auto state_of = [&](int32_t i, int32_t k) -> State& {
            std::vector<State>& row = states[i];
            if (row.empty()) row.resize(g.safe(i).size());
            return row[k];
        };
        // The earliest arrival at vertex j, reached no earlier than lb, that can still gain
        // something: in a safe interval of j not expanded yet, not reached by then already, and
        // able to beat the plan in hand; infinity when there is none.
        auto soonest_gain = [&](int32_t j, double lb, const std::vector<SafeInterval>& sj) {
            double soonest = kInf;
            for (size_t kk = 0; kk < sj.size(); ++kk) {
                if (sj[kk].hi < lb) continue;
                double t = std::max(lb, sj[kk].lo);
                if (t + h(j) >= in.upper || t >= soonest) continue;
                const State& st = state_of(j, static_cast<int32_t>(kk));
                if (st.closed || st.best <= t) continue;
                soonest = t;
            }
            return soonest;
        };
        // Entries are states (j < 0, pos < 0: vertex i in interval k, reached at `t`) or edges not
        // yet evaluated (from state (i, k), expanded at `t`): vertex j, or the neighbour at `pos`
        // of i's list with the next ones behind it. They are keyed by a lower bound of what they
        // can give: an edge's chain is built and searched only when its bound comes up, so the
        // edges the goal is reached without never cost anything (lazy A*; the bound is below
        // every key the edge's states get, so the order stays exact).
        using Entry = std::tuple<double, double, int32_t, int32_t, int32_t, int32_t>;  // key, t, i, k, j, pos
        std::priority_queue<Entry, std::vector<Entry>, std::greater<Entry>> heap;
        // The edge from state (i, k), expanded at t, to i's neighbour at pos, if it can beat `upper`.
        auto offer = [&](int32_t i, int32_t k, double t, int32_t pos) {
            int32_t nb = g.neighbour(i, pos, deadline);
            if (nb < 0) return;
            double f = t + norm(g.at(nb) - g.at(i)) / in.speed + h(nb);
            if (f < in.upper) heap.push({f, t, i, k, -1, pos});  // the rest come later still
        };
        uint64_t root = key(0, k0);
        state_of(0, k0).best = 0.0;
        heap.push({h(0), 0.0, 0, k0, -1, -1});
        while (!heap.empty()) {
            if (deadline.expired()) throw Expired{};
            auto [f, arrival, i, k, j, pos] = heap.top();
            heap.pop();
            uint64_t here = key(i, k);
            if (pos >= 0) {
                j = g.neighbour(i, pos, deadline);
                offer(i, k, arrival, pos + 1);
            }
            if (j >= 0) {
                // Evaluate edge i -> j from state (i, k), left no earlier than `arrival`. It
                // arrives no earlier than lb, and in j's safe interval kk no earlier than its
                // start: a state of j already expanded, or reached by then, or that cannot beat
                // the plan in hand gains nothing from this edge. With none left the edge is
                // dropped; else it waits behind the earliest it can give (which keeps the order
                // exact), so an edge into a place a mover occupies for now costs nothing yet.
                double soonest = soonest_gain(j, arrival + norm(g.at(j) - g.at(i)) / in.speed, g.safe(j));
                if (soonest == kInf) continue;
                if (double later = soonest + h(j); later > f + 1e-12 * (1 + f)) {
                    heap.push({later, arrival, i, k, j, -1});
                    continue;
                }
                auto [found, fresh] = chain_of.try_emplace(key(i, j), -1);
                if (fresh && g.free(i, j)) {
                    found->second = static_cast<int32_t>(chains.size());
                    chains.push_back(build_chain({g.at(i), g.at(j)}, movers, in.speed, in.tol, 0.0, deadline,
                                                 &g.safe(i), &g.safe(j), &arena, &scratch));
                }
                int32_t c = found->second;
                if (c < 0) continue;  // a static obstacle cuts the edge
                const Chain& chain = chains[c];
                ++res.edges;
                ChainSearch& search = searches.back();
                search_chain(search, chain, in.speed, arrival, g.safe(i)[k].hi, deadline, &scratch);
                int32_t last = static_cast<int32_t>(chain.pts.size()) - 1;
                bool used = false;
                int32_t sid = static_cast<int32_t>(searches.size()) - 1;
                for (size_t kk = 0; kk < chain.safe(last).size(); ++kk) {
                    int32_t lab = search.at(last, static_cast<int32_t>(kk));
                    if (lab < 0) continue;
                    double t = search.labels[lab].arrival;
                    State& st = state_of(j, static_cast<int32_t>(kk));
                    if (st.closed || t >= st.best) continue;
                    if (t + h(j) >= in.upper) continue;
                    st.best = t;
                    st.parent = {here, c, sid, lab};
                    heap.push({t + h(j), t, j, static_cast<int32_t>(kk), -1, -1});
                    used = true;
                }
                if (used) searches.emplace_back(ChainSearch::allocator_type(&arena));  // keep this one
                continue;
            }
            State& expanded = state_of(i, k);
            if (expanded.closed) continue;
            expanded.closed = true;
            if (i == 1) {
                // Walk back: each step is one edge's chain timing.
                std::vector<const Parent*> steps;
                for (uint64_t s = here; s != root; s = steps.back()->prev)
                    steps.push_back(&state_of(static_cast<int32_t>(s >> 32), static_cast<int32_t>(s & 0xffffffffu)).parent);
                std::vector<Row> rows;
                for (auto it = steps.rbegin(); it != steps.rend(); ++it) {
                    std::vector<Row> piece;
                    trace_chain(searches[(*it)->search], (*it)->label, chains[(*it)->chain], piece, res.waits);
                    rows.insert(rows.end(), piece.begin() + (rows.empty() ? 0 : 1), piece.end());
                }
                if (rows.empty()) rows.push_back({in.start.x, in.start.y, 0.0});
                res.rows = compact(rows);
                res.status = TimedSearchResult::found;
                res.chains = chains.size();
                return res;
            }
            if (++res.expansions > in.max_expansions) {
                res.status = TimedSearchResult::capped;
                res.chains = chains.size();
                return res;
            }
            offer(i, k, arrival, 0);
        }
        res.status = TimedSearchResult::no_path;
        res.chains = chains.size();
    } catch (const Expired&) {
        res.status = TimedSearchResult::expired;
    }
    return res;
}

}  // namespace detour
