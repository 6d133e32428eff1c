// Safe intervals, stopping chains and velocity tuning (see timing.hpp).
#include "timing.hpp"

#include <algorithm>
#include <map>
#include <optional>
#include <tuple>

namespace detour {

std::vector<Window> merge_windows(std::vector<Window> w) {
    merge_windows_in_place(w);
    return w;
}

void merge_windows_in_place(std::vector<Window>& w) {
    std::sort(w.begin(), w.end(), [](const Window& a, const Window& b) {
        return std::tie(a.lo, a.hi, a.mover) < std::tie(b.lo, b.hi, b.mover);
    });
    // Compacted in place: the union is never longer than its parts.
    size_t kept = 0;
    for (const Window& x : w) {
        if (kept > 0 && x.lo < w[kept - 1].hi) {
            if (x.hi > w[kept - 1].hi) w[kept - 1].hi = x.hi, w[kept - 1].mover = x.mover;
        } else {
            w[kept++] = x;
        }
    }
    w.resize(kept);
}

namespace {

// safe_intervals into `out` (a std::vector, or a chain's pmr one), merging `forbidden` in place.
template <class Out>
void safe_intervals_into(std::vector<Window>& forbidden, double t_from, Out& out) {
    merge_windows_in_place(forbidden);
    out.clear();
    out.reserve(forbidden.size() + 1);
    double t = t_from;
    int32_t blame = -1;
    for (const Window& x : forbidden) {
        if (x.hi <= t) continue;
        if (x.lo > t) out.push_back({t, x.lo, blame});
        t = std::max(t, x.hi);
        blame = x.mover;
    }
    if (t < kInf) out.push_back({t, kInf, blame});
}

// standing_safe into `out`, with the caller's buffers.
template <class Out>
void standing_safe_into(const Movers& movers, V2 p, double t_from, Out& out, ChainScratch& scratch) {
    std::vector<Movers::Interval>& raw = scratch.raw;
    std::vector<Window>& w = scratch.forbidden;
    raw.clear();
    movers.standing(p, t_from, raw);
    w.clear();
    for (const auto& x : raw) w.push_back({x.lo, x.hi, x.mover});
    safe_intervals_into(w, t_from, out);
}

}  // namespace

std::vector<SafeInterval> safe_intervals(std::vector<Window> forbidden, double t_from) {
    std::vector<SafeInterval> out;
    safe_intervals_into(forbidden, t_from, out);
    return out;
}

std::vector<SafeInterval> standing_safe(const Movers& movers, V2 p, double t_from) {
    ChainScratch scratch;
    return standing_safe(movers, p, t_from, scratch);
}

std::vector<SafeInterval> standing_safe(const Movers& movers, V2 p, double t_from, ChainScratch& scratch) {
    std::vector<SafeInterval> out;
    standing_safe_into(movers, p, t_from, out, scratch);
    return out;
}

Chain build_chain(const std::vector<V2>& polyline, const Movers& movers, double speed, double tol, double t_from,
                  Deadline& deadline, const std::vector<SafeInterval>* first_safe,
                  const std::vector<SafeInterval>* last_safe, std::pmr::memory_resource* memory,
                  ChainScratch* scratch) {
    Chain ch{Chain::allocator_type(memory)};
    double s_base = 0;
    size_t n = polyline.size();
    std::optional<ChainScratch> own;  // only for a caller without its own
    ChainScratch& sc = scratch ? *scratch : own.emplace();
    std::vector<double>& cuts = sc.cuts;
    std::vector<std::pair<int64_t, double>>& groups = sc.groups;
    LegRegions& leg = sc.leg;
    std::vector<Window>& hop = sc.hop;
    for (size_t i = 0; i + 1 < n; ++i) {
        if (deadline.expired()) throw Expired{};
        V2 a = polyline[i], b = polyline[i + 1];
        double length = norm(b - a);
        if (length == 0) continue;
        movers.leg_regions(a, b, t_from, leg);
        // One stopping point just before each group of regions (a convex piece of an envelope on
        // one trajectory piece): where its union begins along the leg.
        groups.clear();
        for (const Region& r : leg.regions) groups.push_back({r.group, leg.s_min(r)});
        std::sort(groups.begin(), groups.end());
        cuts.assign(1, 0.0);
        for (size_t g = 0; g < groups.size(); ++g) {
            if (g > 0 && groups[g].first == groups[g - 1].first) continue;  // sorted: the first is the least
            double s_stop = groups[g].second - tol;
            if (0 < s_stop && s_stop < length) cuts.push_back(s_stop);
        }
        std::sort(cuts.begin(), cuts.end());
        cuts.erase(std::unique(cuts.begin(), cuts.end()), cuts.end());
        V2 u = (1.0 / length) * (b - a);
        // Room for this leg's points, growing geometrically (a long polyline has many legs).
        size_t more = std::max(ch.pts.size() + cuts.size() + 1, 2 * ch.pts.capacity());
        if (ch.pts.size() + cuts.size() + 1 > ch.pts.capacity())
            ch.pts.reserve(more), ch.s.reserve(more), ch.vertex.reserve(more), ch.windows.reserve(more);
        for (size_t j = 0; j < cuts.size(); ++j) {
            double s0 = cuts[j], s1 = j + 1 < cuts.size() ? cuts[j + 1] : length;
            ch.pts.push_back(a + s0 * u);
            ch.s.push_back(s_base + s0);
            ch.vertex.push_back(j == 0);
            hop.clear();
            for (const Region& r : leg.regions) {
                double lo, hi;
                if (leg.departures(r, s0, s1, speed, lo, hi)) hop.push_back({lo, hi, r.mover});
            }
            merge_windows_in_place(hop);
            ch.windows.emplace_back(hop.begin(), hop.end());  // exactly sized; none when free
        }
        s_base += length;
    }
    ch.pts.push_back(polyline.back());
    ch.s.push_back(s_base);
    ch.vertex.push_back(1);
    size_t m = ch.pts.size();
    ch.safe_at.resize(m);
    size_t given = (first_safe ? 1 : 0) + (last_safe && (m > 1 || !first_safe) ? 1 : 0);
    if (m > given) ch.own.reserve(m - given);  // an edge between two graph vertices has none of its own
    auto view = [](const auto& v) { return Intervals{v.data(), v.size()}; };
    for (size_t j = 0; j < m; ++j) {
        if (j == 0 && first_safe) ch.safe_at[j] = view(*first_safe);
        else if (j == m - 1 && last_safe) ch.safe_at[j] = view(*last_safe);
        else {
            auto& here = ch.own.emplace_back();  // in the chain's memory
            standing_safe_into(movers, ch.pts[j], t_from, here, sc);
            ch.safe_at[j] = view(here);
        }
    }
    return ch;
}

namespace {

// Earliest tau >= t outside every open window (sorted, disjoint); false if beyond `latest`.
bool earliest_departure(double t, double latest, const std::pmr::vector<Window>& windows, double& tau, int32_t& blame) {
    blame = -1;
    for (const Window& w : windows) {
        if (w.hi <= t) continue;
        if (w.lo >= t) break;
        t = w.hi, blame = w.mover;
    }
    if (t > latest || t > kHorizon) return false;
    tau = t;
    return true;
}

}  // namespace

ChainSearch search_chain(const Chain& chain, double speed, double t_start, double start_latest, Deadline& deadline) {
    ChainSearch out;
    search_chain(out, chain, speed, t_start, start_latest, deadline);
    return out;
}

void search_chain(ChainSearch& out, const Chain& chain, double speed, double t_start, double start_latest,
                  Deadline& deadline, ChainScratch* scratch) {
    out.labels.clear();
    int32_t m = static_cast<int32_t>(chain.pts.size());
    out.base.resize(m + 1);
    for (int32_t j = 0; j < m; ++j) out.base[j + 1] = out.base[j] + static_cast<int32_t>(chain.safe(j).size());
    out.index.assign(out.base[m], -1);
    int32_t k0 = -1;
    for (size_t k = 0; k < chain.safe(0).size(); ++k)
        if (chain.safe(0)[k].lo <= t_start && t_start <= chain.safe(0)[k].hi) {
            k0 = static_cast<int32_t>(k);
            break;
        }
    if (k0 < 0) return;
    using Entry = ChainScratch::Open;
    // The open list, as a heap over the caller's buffer (a search runs thousands of these).
    std::optional<ChainScratch> own;  // only for a caller without its own
    std::vector<Entry>& heap = (scratch ? *scratch : own.emplace()).open;
    heap.clear();
    auto later = std::greater<Entry>();
    out.labels.reserve(out.index.size());
    heap.push_back({t_start, 0, k0, -1, t_start, -1});
    int32_t last = m - 1;
    while (!heap.empty()) {
        if (deadline.expired()) throw Expired{};
        std::pop_heap(heap.begin(), heap.end(), later);
        auto [arrival, j, k, parent, dep, blame] = heap.back();
        heap.pop_back();
        if (out.index[out.base[j] + k] >= 0) continue;
        out.index[out.base[j] + k] = static_cast<int32_t>(out.labels.size());
        out.labels.push_back({arrival, j, k, parent, dep, blame});
        int32_t me = out.index[out.base[j] + k];
        if (j == last) continue;
        double hi = chain.safe(j)[k].hi;
        if (j == 0) hi = std::min(hi, start_latest);
        double dt = (chain.s[j + 1] - chain.s[j]) / speed;
        const auto& next = chain.safe(j + 1);
        for (size_t k2 = 0; k2 < next.size(); ++k2) {
            if (out.index[out.base[j + 1] + k2] >= 0 || next[k2].hi < arrival + dt) continue;
            if (next[k2].lo > hi + dt) break;
            double start = std::max(arrival, next[k2].lo - dt);
            double tau;
            int32_t why;
            if (!earliest_departure(start, std::min(hi, next[k2].hi - dt), chain.windows[j], tau, why)) continue;
            if (why < 0 && tau > arrival) why = next[k2].blame;
            heap.push_back({tau + dt, j + 1, static_cast<int32_t>(k2), me, tau, why});
            std::push_heap(heap.begin(), heap.end(), later);
        }
    }
}

void trace_chain(const ChainSearch& search, int32_t end, const Chain& chain, std::vector<Row>& rows,
                 std::vector<TimedWait>& waits) {
    std::vector<Row> back;
    std::vector<TimedWait> wback;
    int32_t at = end;
    while (at >= 0) {
        const ChainLabel& lab = search.labels[at];
        V2 p = chain.pts[lab.j];
        back.push_back({p.x, p.y, lab.arrival});
        if (lab.parent < 0) break;
        const ChainLabel& par = search.labels[lab.parent];
        V2 pp = chain.pts[par.j];
        if (lab.departure > par.arrival) {
            back.push_back({pp.x, pp.y, lab.departure});
            wback.push_back({pp, par.arrival, lab.departure - par.arrival, lab.blame});
        }
        at = lab.parent;
    }
    rows.insert(rows.end(), back.rbegin(), back.rend());
    waits.insert(waits.end(), wback.rbegin(), wback.rend());
}

std::vector<Row> compact(const std::vector<Row>& rows) {
    if (rows.size() <= 2) return rows;
    std::vector<Row> out{rows[0]};
    for (size_t i = 1; i + 1 < rows.size(); ++i) {
        const Row &a = out.back(), &b = rows[i], &c = rows[i + 1];
        bool waits_here = b.t != c.t && b.x == c.x && b.y == c.y;
        bool waited_before = b.x == a.x && b.y == a.y;
        V2 ab{b.x - a.x, b.y - a.y}, bc{c.x - b.x, c.y - b.y};
        bool straight = std::fabs(cross(ab, bc)) <= 1e-12 * std::max(1.0, dot(ab, ab) + dot(bc, bc)) && dot(ab, bc) > 0;
        if (waits_here || waited_before || !straight) out.push_back(b);
    }
    out.push_back(rows.back());
    return out;
}

TuneResult tune_velocity(const std::vector<V2>& polyline, const Movers& movers, double speed, double tol,
                         Deadline& deadline) {
    TuneResult res;
    try {
        Chain chain = build_chain(polyline, movers, speed, tol, 0.0, deadline);
        ChainSearch search = search_chain(chain, speed, 0.0, kInf, deadline);
        int32_t last = static_cast<int32_t>(chain.pts.size()) - 1;
        int32_t best = -1;
        for (size_t k = 0; k < chain.safe(last).size(); ++k) {
            int32_t id = search.at(last, static_cast<int32_t>(k));
            if (id >= 0 && (best < 0 || search.labels[id].arrival < search.labels[best].arrival)) best = id;
        }
        if (best >= 0) {
            std::vector<Row> rows;
            trace_chain(search, best, chain, rows, res.waits);
            res.rows = compact(rows);
            res.status = TuneResult::found;
            return res;
        }
        // Blocked: the farthest point reached, and the mover that blocks the hop after it.
        if (search.labels.empty()) {
            res.start_never_free = true;
            return res;
        }
        const ChainLabel* far = &search.labels[0];
        for (const ChainLabel& lab : search.labels)
            if (lab.j > far->j || (lab.j == far->j && lab.arrival < far->arrival)) far = &lab;
        res.blocked_at = chain.pts[far->j];
        const auto& w = chain.windows[far->j];
        if (!w.empty()) {
            res.blocked_by = std::max_element(w.begin(), w.end(), [](const Window& a, const Window& b) {
                                 return a.hi < b.hi;
                             })->mover;
        } else {
            for (const SafeInterval& s : chain.safe(far->j + 1))
                if (s.blame >= 0) {
                    res.blocked_by = s.blame;
                    break;
                }
        }
    } catch (const Expired&) {
        res.status = TuneResult::expired;
    }
    return res;
}

std::pair<int32_t, double> timeline_conflict(const std::vector<Row>& rows, const Movers& movers) {
    std::vector<Movers::Interval> raw;
    for (size_t i = 0; i + 1 < rows.size(); ++i) {
        const Row &a = rows[i], &b = rows[i + 1];
        V2 pa{a.x, a.y}, pb{b.x, b.y};
        if (a.x == b.x && a.y == b.y) {
            raw.clear();
            movers.standing(pa, a.t, raw);
            for (const auto& x : raw)
                if (x.lo < b.t && x.hi > a.t) return {x.mover, std::max(x.lo, a.t)};
            continue;
        }
        double length = norm(pb - pa);
        double speed = length / (b.t - a.t);
        LegRegions leg = movers.leg_regions(pa, pb, a.t);
        for (const Region& r : leg.regions) {
            double lo, hi;
            if (leg.departures(r, 0.0, length, speed, lo, hi) && lo < a.t && a.t < hi) return {r.mover, a.t};
        }
    }
    return {-1, 0.0};
}

namespace {
constexpr double kTrailSteps = 16;
}  // namespace

std::vector<V2> side_step_points(const std::vector<V2>& path, const Movers& movers, double margin,
                                 std::vector<V2>* trail) {
    // Per group of regions (one convex piece of an envelope on one trajectory piece): the first,
    // middle and last instant of their union; and, for the trail, the instants between at which
    // the mover has moved on by about half its size (at most kTrailSteps of them per group).
    std::map<int32_t, std::vector<double>> instants, between;
    std::map<int64_t, std::pair<int32_t, std::pair<double, double>>> spans;
    for (size_t i = 0; i + 1 < path.size(); ++i) {
        LegRegions leg = movers.leg_regions(path[i], path[i + 1], 0.0);
        spans.clear();
        for (const Region& r : leg.regions) {
            double lo, hi;
            if (!leg.time_span(r, lo, hi)) continue;
            if (!std::isfinite(hi)) hi = lo;
            auto got = spans.emplace(r.group, std::make_pair(r.mover, std::make_pair(lo, hi)));
            if (!got.second) {
                auto& span = got.first->second.second;
                span.first = std::min(span.first, lo), span.second = std::max(span.second, hi);
            }
        }
        for (const auto& [group, owner_span] : spans) {
            auto [lo, hi] = owner_span.second;
            int32_t mover = owner_span.first;
            auto& v = instants[mover];
            v.insert(v.end(), {lo, 0.5 * (lo + hi), hi});
            const Mover& mv = movers.mover(mover);
            double size = std::max(mv.hi.x - mv.lo.x, mv.hi.y - mv.lo.y);
            double speed = movers.top_speed(mover);
            if (!trail || !(speed > 0) || !(hi > lo)) continue;
            double step = std::max((hi - lo) / kTrailSteps, 0.5 * size / speed);
            auto& b = between[mover];
            for (double t = lo + step; t < hi; t += step) b.push_back(t);
        }
    }
    auto corners_at = [&](int32_t mover, std::vector<double>& times, std::vector<V2>& out) {
        const Mover& mv = movers.mover(mover);
        std::sort(times.begin(), times.end());
        times.erase(std::unique(times.begin(), times.end()), times.end());
        V2 lo{mv.lo.x - margin, mv.lo.y - margin}, hi{mv.hi.x + margin, mv.hi.y + margin};
        const V2 corners[4] = {lo, {hi.x, lo.y}, hi, {lo.x, hi.y}};
        for (double t : times) {
            if (!std::isfinite(t)) continue;
            V2 off = movers.offset_at(mover, t);
            for (V2 c : corners) out.push_back(c + off);
        }
    };
    std::vector<V2> out;
    for (auto& [mover, times] : instants) {
        const Mover& mv = movers.mover(mover);
        times.push_back(0.0);
        times.insert(times.end(), mv.knots.begin(), mv.knots.end());
        corners_at(mover, times, out);
    }
    if (trail)
        for (auto& [mover, times] : between) corners_at(mover, times, *trail);
    return out;
}

}  // namespace detour
