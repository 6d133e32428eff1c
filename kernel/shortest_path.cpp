// A* over tangent points.
//
// A shortest path among the rounded obstacles is a chain of segments tangent to two node circles
// (or leaving the start, or reaching the goal) joined by arcs along one circle, wrapped
// counter-clockwise (sigma +1) or clockwise (-1). A search state (a "label") is the arrival at a
// node's circle along one tangent segment: the node, its wrap, the arrival direction and point,
// and the length so far. Expanding a label tries every tangent segment that leaves the same
// circle after it, the same way round, within the corner's arc; the cost of a successor is the
// arc to its departure point plus the segment. The heuristic is the straight distance from the
// arrival point to the goal: admissible, and consistent because an arc is never shorter than its
// chord, so the first goal label settled is a shortest path.
//
// Laziness keeps the work near the path: segments and arcs are tested for obstacles only when
// their label reaches the top of the heap (most never do); a node's candidate successors are
// gathered from the node grid in bands of growing distance, a band only when a lower bound on
// the f of everything in it comes up (bands pointing away from the goal never do), and sorted
// only as far as they are offered; a label whose arrival another settled label of the same circle
// reaches at no more cost is not expanded.
//
// Among many obstacles the heuristic is good but most tangents are blocked: of the hundreds a
// circle has within the f of the path, on a 10,000-obstacle map, a few dozen are free. The
// circle's reach (StaticMap::reach: how far a free tangent can run, by direction, bounded by the
// obstacles every ray of a sector passes through) drops the provably blocked ones before they
// are ordered or tested, and the bands beyond it (a band records the directions in which the
// next one can still hold a free tangent). A query works a circle's reach out only as far as the
// bands it gathers need, and only for bands of many circles.
//
// The bands of the map's own circles (pruned so), and whether their segments are free, depend on
// the map alone: they are kept in its memo (tangent_memo.hpp) for later queries, which then only
// order them for their own goal.
#include "shortest_path.hpp"

#include <algorithm>
#include <deque>
#include <limits>
#include <memory>
#include <queue>
#include <unordered_map>
#include <utility>

#include "arcs.hpp"
#include "flat_map.hpp"

namespace detour {

namespace {

constexpr int kFirstBand = 3;  // band 0: node-grid rings [0, 3); band b: [3 * 2^(b-1), 3 * 2^b)
constexpr double kAngleTol = 1e-9;
// The distance between two points at distances a and b from one centre, in directions whose
// angle has cosine cosd (the law of cosines).
double chord(double a, double b, double cosd) { return std::sqrt(std::max(0.0, a * a + b * b - 2 * a * b * cosd)); }

// How many items grid g holds in the cells less than r rings from cell (i0, j0).
int32_t within_rings(const Grid& g, int i0, int j0, int r) {
    if (r <= 0) return 0;
    int ia = std::max(0, i0 - r + 1), ib = std::min(g.nx - 1, i0 + r - 1);
    int ja = std::max(0, j0 - r + 1), jb = std::min(g.ny - 1, j0 + r - 1);
    int32_t n = 0;
    for (int j = ja; j <= jb && ia <= ib; ++j) n += g.start[j * g.nx + ib + 1] - g.start[j * g.nx + ia];
    return n;
}

struct Cand {
    int32_t to;
    int8_t sigma;
    V2 d, dep, arr;
    double len;
};

// One band of a circle's tangents as this query walks them: by key (the length plus the straight
// distance from the arrival to the goal: f less the arc and g), cheapest first. A query reads few
// of them, so they are keyed a sector at a time, a sector only when a lower bound on its keys
// comes up (`bound`, cheapest first), and sorted only as far as they are read (a min-heap of the
// keyed rest). The order is that of a full sort by (key, index).
struct BandView {
    using Keyed = std::pair<double, int32_t>;  // key, index in the band
    const TangentBand* band = nullptr;         // the memo's, or `own`
    std::unique_ptr<TangentBand> own;
    std::vector<Keyed> sorted, rest;
    std::vector<std::pair<double, int>> bound;  // (lower bound of its keys, sector), cheapest first
    size_t next = 0;                            // sectors bound[0, next) are keyed
    V2 goal;

    int32_t size() const { return static_cast<int32_t>(band->tangents.size()); }
    double rest_top() const { return rest.empty() ? kInf : rest.front().first; }
    double sector_top() const { return next < bound.size() ? bound[next].first : kInf; }
    // The k-th key and index (k < size()).
    const Keyed& at(int32_t k) {
        while (static_cast<int32_t>(sorted.size()) <= k) {
            if (sector_top() <= rest_top()) {
                key_sector(bound[next++].second);
                continue;
            }
            std::pop_heap(rest.begin(), rest.end(), std::greater<Keyed>());
            sorted.push_back(rest.back());
            rest.pop_back();
        }
        return sorted[k];
    }
    // A lower bound of the k-th key that keys nothing (k <= the count read so far).
    double peek(int32_t k) const {
        if (k < static_cast<int32_t>(sorted.size())) return sorted[k].first;
        return std::min(rest_top(), sector_top());
    }

  private:
    static constexpr double kInf = std::numeric_limits<double>::infinity();
    void key_sector(int s) {
        const std::vector<Tangent>& ts = band->tangents;
        for (int32_t k = band->sector_start[s]; k < band->sector_start[s + 1]; ++k) {
            V2 r = goal - ts[k].arr;
            rest.push_back({ts[k].len + std::sqrt(dot(r, r)), k});
            std::push_heap(rest.begin(), rest.end(), std::greater<Keyed>());
        }
    }
};

struct Label {
    int32_t node;
    int8_t sigma;
    V2 d_in;  // arrival direction (unit)
    V2 p;     // arrival point
    V2 from;  // departure point on the parent's circle
    double g;
    double theta;  // arc swept on the parent's circle before leaving
    int32_t parent;
    std::atomic<uint8_t>* segment;  // the state of the segment from the parent, or null (to the goal)
};

// A heap entry: an unchecked label (band -1), or a settled label's cursor into the sorted
// successors of one band (pos >= 0: the next to offer; pos -1: the band is not gathered yet).
struct Entry {
    double f, g;
    int32_t label;
    int32_t band;
    int32_t pos;
    bool operator<(const Entry& o) const { return f > o.f || (f == o.f && g < o.g); }
};

template <class T>
std::vector<T> reserved(size_t n) {
    std::vector<T> v;
    v.reserve(n);
    return v;
}

class Search {
  public:
    Search(const StaticMap& m, V2 start, V2 goal, Deadline& deadline)
        : m_(m), nodes_(m.nodes()), n_(static_cast<int32_t>(nodes_.size())), start_(start), goal_(goal),
          deadline_(deadline), heap_(std::less<Entry>(), reserved<Entry>(256)) {
        labels_.reserve(256);
        const Grid& g = m.node_grid();
        rings_ = std::max(g.nx, g.ny) + 1;
        bands_ = 1;
        while ((kFirstBand << (bands_ - 1)) < rings_) ++bands_;
        double need = m.need();
        // A start (goal) that touches an obstacle within the format's tolerance may leave (be
        // reached) along segments keeping its own clearance.
        thr_start_ = m.point_mode() ? 0.0 : std::min(need, m.clearance(start, m.safety(), scratch_) - m.tol());
        thr_goal_ = m.point_mode() ? 0.0 : std::min(need, m.clearance(goal, m.safety(), scratch_) - m.tol());
    }

    PathResult run();

  private:
    V2 centre(int32_t v) const { return v == n_ ? start_ : (v == n_ + 1 ? goal_ : nodes_[v].c); }
    double rho(int32_t v) const { return v >= n_ ? 0.0 : nodes_[v].rho; }
    bool in_cone(int32_t v, int sigma, V2 d) const {
        if (v >= n_ || nodes_[v].full) return true;
        const Node& nd = nodes_[v];
        V2 u = static_cast<double>(sigma) * d;
        return cross(nd.ein, u) >= -kAngleTol && cross(u, nd.eout) >= -kAngleTol;
    }
    // Arc swept on label L's circle to leave along d, or -1 when a taut path cannot.
    double sweep(const Label& L, V2 d) const {
        if (L.node == n_) return 0.0;
        double a = std::atan2(L.sigma * cross(L.d_in, d), dot(L.d_in, d));
        if (a < 0) a += kTwoPi;
        if (a > kTwoPi - kAngleTol) a = 0.0;
        const Node& nd = nodes_[L.node];
        if (!nd.full && a > nd.turn + kAngleTol) return -1.0;
        return a;
    }
    uint64_t edge_key(int32_t a, int sa, int32_t b, int sb) const {
        uint64_t width = 2 * static_cast<uint64_t>(n_ + 2);
        return (2 * static_cast<uint64_t>(a) + (sa > 0)) * width + 2 * static_cast<uint64_t>(b) + (sb > 0);
    }
    BandView& band(int32_t v, int sigma, int b);

    bool tangent_to(int32_t v, int sigma, int32_t w, int sw, Cand& k) const;
    // A start touching node w's circle (no tangent from it) joins the circle where it stands.
    bool on_circle(int32_t v, int32_t w, int sw, Cand& k) const {
        if (v != n_ || nodes_[w].rho <= 0) return false;
        const Node& nd = nodes_[w];
        V2 r = start_ - nd.c;
        double n = norm(r);
        if (!(n > 0) || n > nd.rho * (1 + 1e-9) + m_.tol()) return false;
        V2 u{r.x / n, r.y / n};
        k.d = static_cast<double>(sw) * left(u);
        k.dep = start_;
        k.arr = nd.c + nd.rho * u;
        k.len = norm(k.arr - start_);
        return true;
    }
    void expand(int32_t id);
    void offer(int32_t id, int b, int32_t pos);
    void push(int32_t id, const Cand& k, std::atomic<uint8_t>* segment);
    double band_bound(const Label& L, int b, const std::bitset<Reach::kSectors>& onward) const;
    // Returns the sectors through which band b + 1 may hold free tangents (TangentBand::onward).
    std::bitset<Reach::kSectors> gather(int32_t v, int sigma, int b, std::vector<Tangent>& out,
                                        std::vector<uint8_t>& sectors);
    // The shortest length of a tangent of band b of circle v.
    double band_min(int32_t v, int b) const {
        return std::max(0.0, ((kFirstBand << (b - 1)) - 1) * m_.node_grid().cell - rho(v) - m_.max_rho());
    }
    bool valid(const Label& L);
    bool dominated(const Label& L);
    void tick() {
        if (deadline_.expired()) throw Expired{};
    }

    const StaticMap& m_;
    const std::vector<Node>& nodes_;
    int32_t n_;
    V2 start_, goal_;
    Deadline& deadline_;
    Scratch scratch_;
    double thr_start_, thr_goal_;
    int rings_, bands_;
    std::vector<Label> labels_;
    std::priority_queue<Entry> heap_;
    FlatMap<int32_t> band_index_;  // (circle, wrap, band) -> 1 + its view in views_
    std::deque<BandView> views_;
    std::unordered_map<uint64_t, Reach> reach_;  // by circle and wrap, as far as worked out
    std::vector<Tangent> found_;  // a band being gathered (scratch, reused)
    std::vector<uint8_t> sectors_;
    FlatMap<int8_t> segment_ok_;  // segments to the goal: 1 free, 2 blocked
    FlatMap<int32_t> closed_;     // edge -> 1 + settled label
    // (node, sigma) -> the first labels settled there (dominated() looks at no more).
    struct Settled {
        int32_t n = 0;
        int32_t id[8];
    };
    FlatMap<Settled> at_;
    uint64_t expansions_ = 0, pushes_ = 0;
};

// The tangent from circle v wrapped sigma to circle w wrapped sw that a taut path may take: in
// both cones, both ends in the workspace (a start touching w joins it where it stands).
bool Search::tangent_to(int32_t v, int sigma, int32_t w, int sw, Cand& k) const {
    const Node& nd = nodes_[w];
    k.to = w;
    k.sigma = static_cast<int8_t>(sw);
    if (!tangent(centre(v), sigma * rho(v), nd.c, sw * nd.rho, k.d, k.dep, k.arr, k.len) && !on_circle(v, w, sw, k))
        return false;
    if (!in_cone(v, sigma, k.d) || !in_cone(w, sw, k.d)) return false;
    return m_.in_workspace(k.dep) && m_.in_workspace(k.arr);
}

BandView& Search::band(int32_t v, int sigma, int b) {
    uint64_t key = (static_cast<uint64_t>(v) * 2 + (sigma > 0)) * 64 + static_cast<uint64_t>(b);
    if (int32_t* hit = band_index_.find(key)) return views_[*hit - 1];
    BandView view;
    TangentMemo& memo = m_.tangent_memo();
    // The start's band is the query's own; so would be a band beyond the memo's slots (a grid of
    // more than 3 * 2^30 cells a side: none is ever built, but the slots are counted).
    const bool shared = v < n_ && b < TangentMemo::kMaxBands;
    if (shared) view.band = memo.find(v, sigma, b);
    if (!view.band) {
        view.own = std::make_unique<TangentBand>();
        found_.clear(), sectors_.clear();
        auto onward = gather(v, sigma, b, found_, sectors_);
        view.own->seal(found_, sectors_);
        view.own->onward = onward;
        if (shared) view.band = memo.keep(v, sigma, b, view.own);
        if (!view.band) view.band = view.own.get();
        if (view.band != view.own.get()) view.own.reset();
    }
    // Every tangent of band b is at least lmin long (band_bound), so one leaving in sector s
    // has a key of at least lmin plus the distance from the goal to the arc of radius lmin round
    // the centre over the sector's directions, less the circle's radius (less a rounding margin).
    view.goal = goal_;
    view.rest.reserve(view.band->tangents.size());
    view.bound.reserve(TangentBand::kSectors);
    double lmin = b == 0 ? 0.0 : band_min(v, b);
    // The nearest point of that arc is its point towards the goal when the sector holds the
    // goal's direction u, else its edge nearest u (the one more aligned with it).
    V2 c = centre(v), e = goal_ - c;
    double dist = norm(e), margin = 1e-9 * (1 + lmin + dist);
    V2 u = dist > 0 ? (1.0 / dist) * e : V2{1, 0};
    const V2* edge = TangentBand::Sector::edges();
    for (int sec = 0; sec < TangentBand::kSectors; ++sec) {
        if (view.band->sector_start[sec] == view.band->sector_start[sec + 1]) continue;
        V2 lo = edge[sec], hi = edge[sec + 1];
        double near;
        if (cross(lo, u) >= -1e-9 && cross(u, hi) >= -1e-9) {
            near = std::fabs(dist - lmin);
        } else {
            near = chord(dist, lmin, std::max(dot(lo, u), dot(hi, u)));
        }
        view.bound.push_back({lmin + std::max(0.0, near - rho(v)) - margin, sec});
    }
    std::sort(view.bound.begin(), view.bound.end());
    views_.push_back(std::move(view));
    band_index_[key] = static_cast<int32_t>(views_.size());
    return views_.back();
}

// The tangents of band b from circle v wrapped sigma, in the order of the grid walk, less those
// the circle's reach proves blocked (worked out as far as the band's tangents can run).
std::bitset<Reach::kSectors> Search::gather(int32_t v, int sigma, int b, std::vector<Tangent>& out,
                                            std::vector<uint8_t>& sectors) {
    const Grid& g = m_.node_grid();
    V2 c = centre(v);
    int i0 = g.cx(c.x), j0 = g.cy(c.y);
    int lo = b == 0 ? 0 : (kFirstBand << (b - 1)), hi = b == 0 ? kFirstBand : (kFirstBand << b);
    hi = std::min(hi, rings_ + 1);
    // A node of a ring below hi is within (hi + 1) sqrt(2) cells of c, and a tangent is never
    // longer than the distance between the centres.
    // The reach pays where a band holds many circles (most of whose tangents are then blocked);
    // a band of fewer is cheaper to gather whole (StaticMap::kReachFrom).
    const Reach* R = nullptr;
    if (v < n_ && within_rings(g, i0, j0, hi) - within_rings(g, i0, j0, lo) >= m_.reach_from()) {
        Reach& here = reach_[2 * static_cast<uint64_t>(v) + (sigma > 0)];
        m_.reach(v, sigma, (hi + 1) * 1.4142136 * g.cell, here, scratch_);
        R = &here;
    }
    // A cell whose every point is seen from c outside the cone of departure directions (widened
    // by what the radii can turn a tangent) holds no candidate: skip it whole.
    const bool coned = v < n_ && !nodes_[v].full;
    const double turn = coned ? nodes_[v].turn : 0.0;
    const V2 from = coned ? static_cast<double>(sigma) * nodes_[v].ein : V2{1, 0};
    const double reach_slack = 1e-9 * (R ? R->longest : 0.0) + m_.tol();
    static_assert(Reach::kSectors % TangentBand::kSectors == 0, "a band's sector is whole reach sectors");
    constexpr int kFine = Reach::kSectors / TangentBand::kSectors;
    // The cone widened for ring r, as its two edge directions: set once per ring from the
    // nearest a cell centre of the ring can be (so the widening holds for all its cells).
    bool cone_on = false, cone_wide = false;
    V2 cone_lo{1, 0}, cone_hi{1, 0};
    auto set_ring = [&](int r) {
        // A ring-r cell's centre is at least dist from c and its nodes within h of the centre;
        // a tangent between circles of radii rho(v) and rho(w) turns from the line of their
        // centres by at most asin((rho(v) + rho(w)) / distance).
        cone_on = false;
        if (!coned) return;
        double dist = (r - 0.5) * g.cell, h = 0.7072 * g.cell, radii = rho(v) + m_.max_rho();
        if (!(dist > h) || !(dist - h > radii)) return;
        double widen = std::asin(h / dist) + std::asin(radii / (dist - h)) + kAngleTol;
        double span = turn + 2 * widen;
        if (span >= kTwoPi) return;
        cone_on = true;
        cone_wide = span > M_PI;
        auto rotate = [](V2 d, double a) {
            double ca = std::cos(a), sa = std::sin(a);
            return V2{d.x * ca - d.y * sa, d.x * sa + d.y * ca};
        };
        cone_lo = rotate(from, -widen), cone_hi = rotate(from, turn + widen);
    };
    auto outside_cone = [&](int i, int j) {
        if (!cone_on) return false;
        V2 mid{g.x0 + (i + 0.5) * g.cell - c.x, g.y0 + (j + 0.5) * g.cell - c.y};
        if (cone_wide)  // strictly inside the (narrow) complement, from cone_hi round to cone_lo
            return cross(cone_hi, mid) > 0 && cross(mid, cone_lo) > 0;
        return cross(cone_lo, mid) < 0 || cross(mid, cone_hi) < 0;
    };
    // A cell whose every tangent would be longer than the reach in its direction holds nothing
    // free: its nodes are within h of its centre (distance dist from c), so their tangents leave
    // within `widen` of the centre's direction and are at least dist - h - radii long.
    auto beyond = [&](int i, int j) {
        if (!R) return false;
        V2 mid{g.x0 + (i + 0.5) * g.cell - c.x, g.y0 + (j + 0.5) * g.cell - c.y};
        double dist = norm(mid), h = 0.7072 * g.cell, radii = rho(v) + m_.max_rho();
        double near = dist - h - radii;
        if (!(near > 0)) return false;
        double widen = std::asin(h / dist) + std::asin(radii / (dist - h)) + kAngleTol;
        if (!(widen < 0.5 * M_PI)) return false;
        constexpr int K = Reach::kSectors;
        constexpr double w = kTwoPi / K;
        double a = std::atan2(mid.y, mid.x) + M_PI;
        int s0 = static_cast<int>(std::floor((a - widen) / w)), s1 = static_cast<int>(std::floor((a + widen) / w));
        for (int s = s0; s <= s1; ++s)
            if (R->d[(s % K + K) % K] + reach_slack >= near) return false;
        return true;
    };
    auto take = [&](int i, int j) {
        if (outside_cone(i, j) || beyond(i, j)) return;
        for (const int32_t* w = g.begin(i, j); w != g.end(i, j); ++w) {
            if (*w == v) continue;
            const Node& nd = nodes_[*w];
            // A tangent leaves within asin((rho(v) + rho(w)) / D) of the centres' direction e
            // (length D), so a direction in a cone is within that of e: the cross products
            // against the cone's sides, scaled by D, are at least -(rho(v) + rho(w)) less the
            // angle tolerance. This settles most pairs without the tangent (not a start
            // touching the circle: it joins the circle along no tangent).
            V2 e = nd.c - c;
            double slack = rho(v) + nd.rho + (kAngleTol + 1e-12) * (std::fabs(e.x) + std::fabs(e.y));
            bool start_on = v == n_;
            if (!start_on && coned) {
                V2 ue = static_cast<double>(sigma) * e;
                if (cross(nodes_[v].ein, ue) < -slack || cross(ue, nodes_[v].eout) < -slack) continue;
            }
            for (int sw : {1, -1}) {
                if (!start_on && !nd.full) {
                    V2 ue = static_cast<double>(sw) * e;
                    if (cross(nd.ein, ue) < -slack || cross(ue, nd.eout) < -slack) continue;
                }
                Cand k;
                if (!tangent_to(v, sigma, *w, sw, k)) continue;
                int fine = Reach::Sector::of(k.d);
                if (R && k.len > R->d[fine] + reach_slack) continue;
                out.push_back({k.to, k.sigma, k.arr, k.len});
                sectors.push_back(static_cast<uint8_t>(fine / kFine));
            }
        }
    };
    for (int r = lo; r < hi; ++r) {
        tick();
        // A node of ring r is at least r - 1 cells from c.
        if (R && r >= 1 && (r - 1) * g.cell - rho(v) - m_.max_rho() > R->longest + reach_slack) break;
        set_ring(r);
        g.for_ring(i0, j0, r, take);
    }
    std::bitset<Reach::kSectors> onward;
    if (!R) return onward.set();
    if (b + 1 >= bands_) return onward;
    double next = band_min(v, b + 1);
    for (int s = 0; s < Reach::kSectors; ++s) onward[s] = R->d[s] + reach_slack >= next;
    return onward;
}

// A lower bound of f over band b's tangents of label L's circle: each is at least lmin long and
// leaves within the corner's cone and through a sector of `onward`, so its end is at least as far
// from the goal as the nearest point at distance lmin from the centre in those directions, less
// the circle's radius.
double Search::band_bound(const Label& L, int b, const std::bitset<Reach::kSectors>& onward) const {
    double rb = rho(L.node);
    double lmin = band_min(L.node, b);
    V2 c = centre(L.node), e = goal_ - c;
    double dist = norm(e);
    double to_goal;
    if (L.node >= n_ || nodes_[L.node].full) {
        to_goal = std::fabs(dist - lmin);
    } else {
        const Node& nd = nodes_[L.node];
        Arc reach{c, lmin, static_cast<double>(L.sigma) * nd.ein, nd.turn, 1};
        to_goal = reach.distance(goal_);
    }
    if (!onward.all()) {
        // The open sectors nearest the goal's direction u, one each way round, are the nearest.
        constexpr int K = Reach::kSectors;
        V2 u = dist > 0 ? (1.0 / dist) * e : V2{1, 0};
        const V2* edge = Reach::Sector::edges();
        const int su = Reach::Sector::of(u);
        double nearest = std::fabs(dist - lmin);
        if (!onward[su]) {
            double cosd = -1;
            for (int j = 1; j < K; ++j)
                if (onward[(su + j) % K]) {
                    cosd = std::max(cosd, dot(edge[(su + j) % K], u));
                    break;
                }
            for (int j = 1; j < K; ++j)
                if (onward[(su - j + K) % K]) {
                    cosd = std::max(cosd, dot(edge[(su - j + K) % K + 1], u));
                    break;
                }
            nearest = chord(dist, lmin, cosd);
        }
        to_goal = std::max(to_goal, nearest - 1e-9 * (1 + lmin + dist));
    }
    return L.g + lmin + std::max(0.0, to_goal - rb);
}

// Offers candidate `pos` of band `b` of settled label `id` (as an unchecked label) and puts the
// cursor back for the next one: the heap holds one entry per cursor, not one per candidate.
void Search::offer(int32_t id, int b, int32_t pos) {
    BandView& view = band(labels_[id].node, labels_[id].sigma, b);
    if (pos == 0 && b + 1 < bands_ && view.band->onward.any()) {
        // The next band waits behind its own bound, whatever this band's cursor does.
        const Label& L = labels_[id];
        heap_.push({std::max(band_bound(L, b + 1, view.band->onward), L.g), L.g, id, b + 1, -1});
    }
    if (pos < view.size()) {
        int32_t k = view.at(pos).second;
        const Tangent& t = view.band->tangents[k];
        Cand c;
        // The same computation that put it in the band, for its direction and departure point.
        if (tangent_to(labels_[id].node, labels_[id].sigma, t.to, t.sigma, c)) push(id, c, &view.band->state[k]);
        const Label& L = labels_[id];
        if (pos + 1 < view.size()) heap_.push({L.g + view.peek(pos + 1), L.g, id, b, pos + 1});
    }
}

void Search::push(int32_t id, const Cand& k, std::atomic<uint8_t>* segment) {
    const Label& L = labels_[id];
    double th = sweep(L, k.d);
    if (th < 0) return;
    if (closed_.contains(edge_key(L.node, L.sigma, k.to, k.sigma))) return;
    double g = L.g + rho(L.node) * th + k.len;
    V2 r = goal_ - k.arr;
    Label nl{k.to, k.sigma, k.d, k.arr, k.dep, g, th, id, segment};
    labels_.push_back(nl);
    heap_.push({g + std::sqrt(dot(r, r)), g, static_cast<int32_t>(labels_.size() - 1), -1, 0});
    ++pushes_;
}

void Search::expand(int32_t id) {
    ++expansions_;
    const Label L = labels_[id];
    // Straight to the goal.
    Cand k;
    k.to = n_ + 1;
    k.sigma = 0;
    bool ok = tangent(centre(L.node), L.sigma * rho(L.node), goal_, 0.0, k.d, k.dep, k.arr, k.len);
    if (!ok && L.node < n_ && rho(L.node) > 0) {
        // A goal touching this circle: reached along the arc.
        V2 r = goal_ - centre(L.node);
        double n = norm(r);
        if (n > 0 && n <= rho(L.node) * (1 + 1e-9) + m_.tol()) {
            V2 u{r.x / n, r.y / n};
            k.d = static_cast<double>(L.sigma) * left(u);
            k.dep = k.arr = goal_;
            k.len = 0.0;
            ok = true;
        }
    }
    if (ok && in_cone(L.node, L.sigma, k.d) && m_.in_workspace(k.dep)) push(id, k, nullptr);
    // On round the same circle, the same way (a taut path never turns against an obstacle).
    offer(id, 0, 0);
}

bool Search::valid(const Label& L) {
    const Label& P = labels_[L.parent];
    bool ok;
    auto test = [&] {
        double thr = m_.need();
        if (P.node == n_) thr = std::min(thr, thr_start_);
        if (L.node == n_ + 1) thr = std::min(thr, thr_goal_);
        return m_.segment_free(L.from, L.p, thr, scratch_);
    };
    if (L.segment) {  // a tangent of a band: its state is kept with it
        uint8_t state = L.segment->load(std::memory_order_relaxed);
        if (state == kSegmentUnknown) {
            state = test() ? kSegmentFree : kSegmentBlocked;
            L.segment->store(state, std::memory_order_relaxed);
        }
        ok = state == kSegmentFree;
    } else {
        uint64_t key = edge_key(P.node, P.sigma, L.node, L.sigma);
        if (int8_t* hit = segment_ok_.find(key)) {
            ok = *hit == 1;
        } else {
            ok = test();
            segment_ok_[key] = ok ? 1 : 2;
        }
    }
    if (!ok) return false;
    double r = rho(P.node);
    if (r > 0 && L.theta > 0) {
        V2 c = centre(P.node);
        Arc arc{c, r, (1.0 / r) * (P.p - c), L.theta, P.sigma};
        if (!m_.arc_free(arc, scratch_)) return false;
    }
    return true;
}

bool Search::dominated(const Label& L) {
    if (L.node >= n_) return false;
    const Settled* here = at_.find(2 * static_cast<uint64_t>(L.node) + (L.sigma > 0));
    if (!here) return false;
    double r = rho(L.node);
    for (int32_t k = 0; k < here->n; ++k) {
        const Label& O = labels_[here->id[k]];
        double th = sweep(O, L.d_in);
        if (th < 0 || O.g + r * th > L.g + 1e-12 * (1 + L.g)) continue;
        if (r > 0 && th > 0) {
            V2 c = centre(L.node);
            Arc arc{c, r, (1.0 / r) * (O.p - c), th, O.sigma};
            if (!m_.arc_free(arc, scratch_)) continue;
        }
        return true;
    }
    return false;
}

PathResult Search::run() {
    PathResult out;
    if (!m_.in_workspace(start_) || !m_.in_workspace(goal_)) {
        out.status = PathStatus::outside_workspace;
        return out;
    }
    labels_.push_back({n_, 0, {0, 0}, start_, start_, 0.0, 0.0, -1, nullptr});
    expand(0);
    int32_t found = -1;
    while (!heap_.empty()) {
        tick();
        Entry e = heap_.top();
        heap_.pop();
        if (e.band >= 0) {
            offer(e.label, e.band, std::max(e.pos, 0));
            continue;
        }
        const Label L = labels_[e.label];
        const Label& P = labels_[L.parent];
        uint64_t key = edge_key(P.node, P.sigma, L.node, L.sigma);
        if (closed_.contains(key)) continue;
        if (!valid(L)) continue;
        closed_[key] = e.label + 1;
        if (L.node == n_ + 1) {
            found = e.label;
            break;
        }
        if (dominated(L)) continue;
        Settled& here = at_[2 * static_cast<uint64_t>(L.node) + (L.sigma > 0)];
        if (here.n < 8) here.id[here.n++] = e.label;
        expand(e.label);
    }
    out.expansions = expansions_;
    out.pushes = pushes_;
    out.checks = scratch_.checks;
    if (found < 0) return out;
    // The chain of labels, then the polyline: tangent points, arcs circumscribed.
    std::vector<int32_t> chain;
    for (int32_t v = found; v >= 0; v = labels_[v].parent) chain.push_back(v);
    std::reverse(chain.begin(), chain.end());
    out.points.push_back(start_);
    out.length = labels_[found].g;
    std::vector<V2> arc_pts;
    for (size_t k = 1; k < chain.size(); ++k) {
        const Label& L = labels_[chain[k]];
        const Label& P = labels_[L.parent];
        double r = rho(P.node);
        if (r > 0 && L.theta > 0) {
            V2 c = centre(P.node);
            Arc arc{c, r, (1.0 / r) * (P.p - c), L.theta, P.sigma};
            // The circumscribed polyline bulges outwards by r (1 / cos(step / 2) - 1): where that
            // would touch a neighbour, take finer steps.
            double step = kArcStep;
            for (int tries = 0; tries < 12; ++tries) {
                arc_pts.clear();
                circumscribe(arc, step, arc_pts);
                if (m_.polyline_free(arc_pts, m_.need(), scratch_)) break;
                step *= 0.5;
            }
            arc_pts.back() = L.from;  // exactly where the tested segment leaves
            out.points.insert(out.points.end(), arc_pts.begin() + 1, arc_pts.end());
        }
        out.points.push_back(L.p);
    }
    // Drop repeated points (tangent point = departure point when nothing was swept).
    std::vector<V2> clean;
    for (V2 p : out.points)
        if (clean.empty() || clean.back().x != p.x || clean.back().y != p.y) clean.push_back(p);
    out.points.swap(clean);
    out.status = PathStatus::found;
    return out;
}

}  // namespace

PathResult shortest_path(const StaticMap& m, V2 start, V2 goal, Deadline& deadline) {
    Search search(m, start, goal, deadline);
    try {
        return search.run();
    } catch (const Expired&) {
        PathResult out;
        out.status = PathStatus::expired;
        return out;
    }
}

}  // namespace detour
