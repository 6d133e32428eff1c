// The Python face of the kernel (module planner._kernel), bound with nanobind.
//
// Arrays come in as float64 numpy arrays and are copied into the map, so the map owns its data
// and never changes after it is built; the GIL is released while the kernel works, so queries on
// one map from several threads run in parallel. A deadline (seconds from the call, inf for none)
// is checked inside; on expiry the call raises KernelTimeout and returns nothing late.
#include <nanobind/nanobind.h>
#include <nanobind/ndarray.h>
#include <nanobind/stl/pair.h>
#include <nanobind/stl/tuple.h>
#include <nanobind/stl/unique_ptr.h>

#include <limits>
#include <memory>
#include <stdexcept>

#include "arcs.hpp"
#include "safe_interval.hpp"
#include "shortest_path.hpp"
#include "simplify.hpp"
#include "timing.hpp"

namespace nb = nanobind;
using namespace nb::literals;
using detour::V2;

namespace {

struct KernelTimeout : std::runtime_error {
    using std::runtime_error::runtime_error;
};

using Points = nb::ndarray<const double, nb::ndim<2>, nb::c_contig, nb::device::cpu>;
using Ints = nb::ndarray<const int32_t, nb::ndim<1>, nb::c_contig, nb::device::cpu>;

std::vector<V2> as_points(const Points& a) {
    if (a.shape(0) > 0 && a.shape(1) != 2) throw std::invalid_argument("expected an (n, 2) array");
    std::vector<V2> out(a.shape(0));
    for (size_t k = 0; k < a.shape(0); ++k) out[k] = {a(k, 0), a(k, 1)};
    return out;
}

template <class T>
nb::ndarray<nb::numpy, T> owned(std::vector<T>&& data, std::initializer_list<size_t> shape) {
    auto* heap = new std::vector<T>(std::move(data));
    nb::capsule owner(heap, [](void* p) noexcept { delete static_cast<std::vector<T>*>(p); });
    return nb::ndarray<nb::numpy, T>(heap->data(), shape, owner);
}

std::unique_ptr<detour::StaticMap> build(const Points& vertices, const Ints& offsets, const Points& discs,
                                         double safety, double tol, nb::object workspace, double seconds,
                                         int64_t memo_bytes, int32_t reach_from) {
    std::vector<V2> verts = as_points(vertices);
    std::vector<int32_t> offs(offsets.data(), offsets.data() + offsets.shape(0));
    if (!offs.empty() && (offs.front() != 0 || offs.back() != static_cast<int32_t>(verts.size())))
        throw std::invalid_argument("offsets must run from 0 to the number of vertices");
    for (size_t k = 0; k + 1 < offs.size(); ++k)
        if (offs[k + 1] - offs[k] < 3) throw std::invalid_argument("a polygon needs at least 3 vertices");
    std::vector<detour::Disc> ds;
    if (discs.shape(0) > 0 && discs.shape(1) != 3) throw std::invalid_argument("discs must be (k, 3)");
    for (size_t k = 0; k < discs.shape(0); ++k) ds.push_back({{discs(k, 0), discs(k, 1)}, discs(k, 2)});
    double ws[4] = {0, 0, 0, 0};
    bool has_ws = !workspace.is_none();
    if (has_ws) {
        auto box = nb::cast<std::tuple<double, double, double, double>>(workspace);
        ws[0] = std::get<0>(box), ws[1] = std::get<1>(box), ws[2] = std::get<2>(box), ws[3] = std::get<3>(box);
    }
    std::unique_ptr<detour::StaticMap> out;
    bool expired = false;
    {
        nb::gil_scoped_release release;
        detour::Deadline deadline(seconds);
        try {
            out = std::make_unique<detour::StaticMap>(verts, offs, ds, safety, tol, has_ws, ws, deadline, memo_bytes,
                                                      reach_from);
        } catch (const detour::Expired&) {
            expired = true;
        }
    }
    if (expired) throw KernelTimeout("preparing the map ran out of time");
    return out;
}

using Rows3 = nb::ndarray<const double, nb::ndim<2>, nb::c_contig, nb::device::cpu>;

std::unique_ptr<detour::Movers> build_movers(int32_t count, const Rows3& knots, const Points& tails,
                                             const Points& vertices, const Ints& offsets, const Ints& owners,
                                             double grow, const Rows3& discs) {
    if (count < 0) throw std::invalid_argument("count must be >= 0");
    if (knots.shape(0) > 0 && knots.shape(1) != 4) throw std::invalid_argument("knots must be (k, 4): mover, t, ox, oy");
    std::vector<detour::Knot> ks;
    for (size_t k = 0; k < knots.shape(0); ++k) {
        auto mover = static_cast<int32_t>(knots(k, 0));
        if (mover < 0 || mover >= count) throw std::invalid_argument("a knot's mover is out of range");
        bool first = k == 0 || ks.back().mover != mover;
        if (first && knots(k, 1) != 0.0) throw std::invalid_argument("a mover's first knot is at t = 0");
        if (!first && !(knots(k, 1) > ks.back().t)) throw std::invalid_argument("knot times must increase");
        if (first && k > 0 && mover < ks.back().mover) throw std::invalid_argument("knots must be grouped by mover");
        ks.push_back({mover, knots(k, 1), {knots(k, 2), knots(k, 3)}});
    }
    std::vector<V2> tl = as_points(tails);
    if (tl.size() != static_cast<size_t>(count)) throw std::invalid_argument("one tail velocity per mover");
    std::vector<V2> verts = as_points(vertices);
    std::vector<int32_t> offs(offsets.data(), offsets.data() + offsets.shape(0));
    std::vector<int32_t> own(owners.data(), owners.data() + owners.shape(0));
    if (!offs.empty() && (offs.front() != 0 || offs.back() != static_cast<int32_t>(verts.size())))
        throw std::invalid_argument("offsets must run from 0 to the number of vertices");
    if (!(offs.empty() && own.empty()) && offs.size() != own.size() + 1)
        throw std::invalid_argument("one owner per polygon");
    for (size_t k = 0; k + 1 < offs.size(); ++k)
        if (offs[k + 1] - offs[k] < 3) throw std::invalid_argument("a polygon needs at least 3 vertices");
    for (int32_t o : own)
        if (o < 0 || o >= count) throw std::invalid_argument("a polygon's mover is out of range");
    if (discs.shape(0) > 0 && discs.shape(1) != 4) throw std::invalid_argument("discs must be (k, 4): mover, x, y, r");
    std::vector<detour::DiscPart> ds;
    for (size_t k = 0; k < discs.shape(0); ++k) {
        auto mover = static_cast<int32_t>(discs(k, 0));
        if (mover < 0 || mover >= count) throw std::invalid_argument("a disc's mover is out of range");
        ds.push_back({mover, {discs(k, 1), discs(k, 2)}, discs(k, 3)});
    }
    return std::make_unique<detour::Movers>(count, ks, tl, verts, offs, own, grow, std::move(ds));
}

nb::ndarray<nb::numpy, double> rows_array(const std::vector<detour::Row>& rows) {
    std::vector<double> flat;
    flat.reserve(rows.size() * 3);
    for (const auto& r : rows) flat.insert(flat.end(), {r.x, r.y, r.t});
    size_t n = rows.size();
    return owned(std::move(flat), {n, 3});
}

// Waits as (k, 5) rows: x, y, t, duration, mover (-1: none to blame).
nb::ndarray<nb::numpy, double> waits_array(const std::vector<detour::TimedWait>& waits) {
    std::vector<double> flat;
    for (const auto& w : waits) flat.insert(flat.end(), {w.p.x, w.p.y, w.t, w.duration, static_cast<double>(w.mover)});
    size_t n = waits.size();
    return owned(std::move(flat), {n, 5});
}

std::vector<detour::Row> as_rows(const Rows3& a) {
    if (a.shape(0) > 0 && a.shape(1) != 3) throw std::invalid_argument("expected an (n, 3) array");
    std::vector<detour::Row> out(a.shape(0));
    for (size_t k = 0; k < a.shape(0); ++k) out[k] = {a(k, 0), a(k, 1), a(k, 2)};
    return out;
}

}  // namespace

NB_MODULE(_kernel, m) {
    m.doc() = "Detour's compiled planning kernel (see kernel/ in the source tree).";
    nb::exception<KernelTimeout>(m, "KernelTimeout", PyExc_TimeoutError);
    m.attr("ARC_STEP") = detour::kArcStep;
    m.def(
        "simplify_timed",
        [](const Rows3& rows, double tol) {
            if (rows.shape(0) > 0 && rows.shape(1) != 3) throw std::invalid_argument("expected an (n, 3) array");
            size_t n = rows.shape(0);
            auto* keep = new bool[n];
            detour::simplify_timed(rows.data(), n, tol, keep);
            nb::capsule owner(keep, [](void* p) noexcept { delete[] static_cast<bool*>(p); });
            return nb::ndarray<nb::numpy, bool, nb::ndim<1>>(keep, {n}, owner);
        },
        "rows"_a, "tol"_a,
        "Mask of the rows (x, y, t; times increasing) a timed polyline keeps within tol at every instant.");

    nb::class_<detour::StaticMap>(m, "StaticMap")
        .def_static("build", &build, "vertices"_a, "offsets"_a, "discs"_a, "safety"_a, "tol"_a,
                    "workspace"_a.none(), "seconds"_a, "memo_bytes"_a = -1, "reach_from"_a = -1,
                    "Prepare polygons (CCW vertices, concatenated; offsets) and discs (x, y, r). memo_bytes: what "
                    "the searches' memo may hold (negative: 64 times the map, 1 to 32 MiB); reach_from: how many "
                    "circles a band of the node grid must hold for the search to prune it by reach (negative: the "
                    "default; 0: always).")
        .def_prop_ro("memo_bytes", [](const detour::StaticMap& s) { return s.tangent_memo().bytes(); },
                     "Bytes the searches' memo holds now (at most its budget, counted in nbytes).")
        .def_prop_ro("point_mode", &detour::StaticMap::point_mode)
        .def_prop_ro("need", &detour::StaticMap::need)
        .def_prop_ro("node_count", [](const detour::StaticMap& s) { return s.nodes().size(); })
        .def_prop_ro("feature_count", &detour::StaticMap::feature_count)
        .def_prop_ro("nbytes", &detour::StaticMap::memory_bytes, "Bytes the map holds.")
        .def(
            "nodes",
            [](const detour::StaticMap& s) {
                const auto& ns = s.nodes();
                std::vector<double> c, rho, ein, eout, turn;
                std::vector<uint8_t> full;
                for (const auto& nd : ns) {
                    c.insert(c.end(), {nd.c.x, nd.c.y});
                    ein.insert(ein.end(), {nd.ein.x, nd.ein.y});
                    eout.insert(eout.end(), {nd.eout.x, nd.eout.y});
                    rho.push_back(nd.rho), turn.push_back(nd.turn), full.push_back(nd.full);
                }
                size_t n = ns.size();
                return nb::make_tuple(owned(std::move(c), {n, 2}), owned(std::move(rho), {n}),
                                      owned(std::move(ein), {n, 2}), owned(std::move(eout), {n, 2}),
                                      owned(std::move(turn), {n}), owned(std::move(full), {n}));
            },
            "Node circles: centres, radii, cone edge directions, cone widths, full-circle flags.")
        .def(
            "shortest_path",
            [](const detour::StaticMap& s, double sx, double sy, double gx, double gy, double seconds) {
                detour::PathResult r;
                {
                    nb::gil_scoped_release release;
                    detour::Deadline deadline(seconds);
                    r = detour::shortest_path(s, {sx, sy}, {gx, gy}, deadline);
                }
                if (r.status == detour::PathStatus::expired) throw KernelTimeout("the search ran out of time");
                std::vector<double> flat;
                for (V2 p : r.points) flat.insert(flat.end(), {p.x, p.y});
                size_t k = r.points.size();
                return nb::make_tuple(static_cast<int>(r.status), owned(std::move(flat), {k, 2}), r.length,
                                      r.expansions, r.pushes, r.checks);
            },
            "sx"_a, "sy"_a, "gx"_a, "gy"_a, "seconds"_a,
            "(status, points (k, 2), true length, expansions, pushes, segment checks); status 0 found, "
            "1 no path, 3 start or goal outside the workspace.")
        .def(
            "segments_free",
            [](const detour::StaticMap& s, const Points& a, const Points& b, double thr) {
                std::vector<V2> pa = as_points(a), pb = as_points(b);
                if (pa.size() != pb.size()) throw std::invalid_argument("a and b differ in length");
                std::vector<uint8_t> out(pa.size());
                {
                    nb::gil_scoped_release release;
                    detour::Scratch scratch;
                    for (size_t k = 0; k < pa.size(); ++k) out[k] = s.segment_free(pa[k], pb[k], thr, scratch);
                }
                size_t n = out.size();
                return owned(std::move(out), {n});
            },
            "a"_a, "b"_a, "thr"_a, "Is each segment a[k] b[k] free, keeping clearance thr?")
        .def(
            "reach",
            [](const detour::StaticMap& s, int32_t v, int sigma) {
                if (v < 0 || static_cast<size_t>(v) >= s.nodes().size()) throw std::out_of_range("no such node");
                if (sigma != 1 && sigma != -1) throw std::invalid_argument("sigma is 1 or -1");
                detour::Reach r;
                detour::Scratch scratch;
                s.reach(v, sigma, std::numeric_limits<double>::infinity(), r, scratch);
                return owned(std::vector<double>(r.d, r.d + detour::Reach::kSectors), {size_t{detour::Reach::kSectors}});
            },
            "v"_a, "sigma"_a,
            "Node v's reach wrapped sigma (1: counter-clockwise): for each of the equal sectors of directions "
            "from angle -pi, a length no free tangent leaving the circle in that sector exceeds.")
        .def(
            "points_free",
            [](const detour::StaticMap& s, const Points& p) {
                std::vector<V2> pts = as_points(p);
                std::vector<uint8_t> out(pts.size());
                {
                    nb::gil_scoped_release release;
                    detour::Scratch scratch;
                    for (size_t k = 0; k < pts.size(); ++k) out[k] = s.point_free(pts[k], scratch);
                }
                size_t n = out.size();
                return owned(std::move(out), {n});
            },
            "p"_a, "Is each point outside every forbidden region and inside the workspace?")
        .def(
            "clearance",
            [](const detour::StaticMap& s, double x, double y, double cap) {
                detour::Scratch scratch;
                return s.clearance({x, y}, cap, scratch);
            },
            "x"_a, "y"_a, "cap"_a, "Distance from (x, y) to the nearest obstacle, at most cap.")
        .def(
            "standing_points",
            [](const detour::StaticMap& s, double step) {
                if (!(step > 0)) throw std::invalid_argument("step must be positive");
                detour::StandingPoints sp;
                {
                    nb::gil_scoped_release release;
                    sp = detour::standing_points(s, step);
                }
                auto flat = [](const std::vector<V2>& v) {
                    std::vector<double> f;
                    f.reserve(2 * v.size());
                    for (V2 p : v) f.insert(f.end(), {p.x, p.y});
                    return f;
                };
                size_t n = sp.p.size();
                return nb::make_tuple(owned(flat(sp.p), {n, 2}), owned(flat(sp.ein), {n, 2}), owned(flat(sp.eout), {n, 2}));
            },
            "step"_a,
            "The free standing points (n, 2) and the directions (n, 2) of the circumscribing polyline's incoming "
            "and outgoing sides at each: every node circle's arc circumscribed in steps of at most `step` radians "
            "(a point robot's corner: the corner).")
        .def(
            "timed_search",
            [](const detour::StaticMap& s, const detour::Movers& mv, const Points& pts, const Points& ein,
               const Points& eout, double sx, double sy, double gx, double gy, const Points& path, double margin, double speed,
               double tol, double upper, uint64_t max_expansions, double seconds) {
                detour::StandingPoints sp{as_points(pts), as_points(ein), as_points(eout)};
                if (sp.ein.size() != sp.p.size() || sp.eout.size() != sp.p.size())
                    throw std::invalid_argument("one pair of side directions per standing point");
                if (!(speed > 0)) throw std::invalid_argument("speed must be positive");
                detour::TimedSearchInput in{{sx, sy}, {gx, gy}, speed, tol, upper, max_expansions, {}, {}};
                std::vector<V2> line = as_points(path);
                detour::TimedSearchResult r;
                {
                    nb::gil_scoped_release release;
                    in.extra = detour::side_step_points(line, mv, margin, &in.trail);
                    detour::Deadline deadline(seconds);
                    r = detour::timed_search(s, sp, mv, in, deadline);
                }
                if (r.status == detour::TimedSearchResult::expired)
                    throw KernelTimeout("the safe-interval search ran out of time");
                return nb::make_tuple(static_cast<int>(r.status), rows_array(r.rows), waits_array(r.waits),
                                      r.expansions, r.graph_vertices, r.chains, r.edges);
            },
            "movers"_a, "points"_a, "ein"_a, "eout"_a, "sx"_a, "sy"_a, "gx"_a, "gy"_a, "path"_a, "margin"_a, "speed"_a,
            "tol"_a, "upper"_a, "max_expansions"_a, "seconds"_a,
            "Earliest arrival over the standing points' graph among the movers, with the side-step and trail "
            "points of `path` (the static shortest path) grown by `margin`: (status 0 found / 1 no path "
            "/ 3 capped / 4 start blocked, rows (m, 3), waits (k, 5), expansions, graph vertices, chains built, "
            "chain searches).")
;

    nb::class_<detour::Movers>(m, "Movers")
        .def_static("build", &build_movers, "count"_a, "knots"_a, "tails"_a, "vertices"_a, "offsets"_a,
                    "owners"_a, "grow"_a, "discs"_a,
                    "Movers from trajectory knots (mover, t, ox, oy; grouped by mover, times increasing from "
                    "0), tail velocities (count, 2), simple CCW polygons (concatenated, offsets, owner per "
                    "polygon) grown by `grow`, and discs (mover, x, y, r).")
        .def(
            "standing",
            [](const detour::Movers& mv, double x, double y, double t_from) {
                std::vector<detour::Movers::Interval> raw;
                mv.standing({x, y}, t_from, raw);
                std::vector<double> flat;
                for (const auto& r : raw) flat.insert(flat.end(), {r.lo, r.hi, static_cast<double>(r.mover)});
                size_t n = raw.size();
                return owned(std::move(flat), {n, 3});
            },
            "x"_a, "y"_a, "t_from"_a, "Open intervals (lo, hi, mover) when standing at (x, y) is forbidden.")
        .def(
            "safe",
            [](const detour::Movers& mv, double x, double y, double t_from) {
                std::vector<double> flat;
                for (const auto& r : detour::standing_safe(mv, {x, y}, t_from))
                    flat.insert(flat.end(), {r.lo, r.hi, static_cast<double>(r.blame)});
                size_t n = flat.size() / 3;
                return owned(std::move(flat), {n, 3});
            },
            "x"_a, "y"_a, "t_from"_a, "Closed safe intervals (lo, hi, blame) of standing at (x, y).")
        .def(
            "departures",
            [](const detour::Movers& mv, double ax, double ay, double bx, double by, double speed, double t_from) {
                detour::LegRegions leg = mv.leg_regions({ax, ay}, {bx, by}, t_from);
                double length = detour::norm(V2{bx - ax, by - ay});
                std::vector<detour::Window> w;
                for (const auto& r : leg.regions) {
                    double lo, hi;
                    if (leg.departures(r, 0.0, length, speed, lo, hi)) w.push_back({lo, hi, r.mover});
                }
                std::vector<double> flat;
                for (const auto& x : detour::merge_windows(std::move(w)))
                    flat.insert(flat.end(), {x.lo, x.hi, static_cast<double>(x.mover)});
                size_t n = flat.size() / 3;
                return owned(std::move(flat), {n, 3});
            },
            "ax"_a, "ay"_a, "bx"_a, "by"_a, "speed"_a, "t_from"_a,
            "Merged open windows (lo, hi, mover) of departure times from a that meet a mover on the way "
            "to b at `speed`.")
        .def(
            "regions",
            [](const detour::Movers& mv, double ax, double ay, double bx, double by, double t_from) {
                detour::LegRegions leg = mv.leg_regions({ax, ay}, {bx, by}, t_from);
                std::vector<double> flat;
                for (const auto& r : leg.regions) {
                    double lo = 0, hi = 0;
                    leg.time_span(r, lo, hi);
                    flat.insert(flat.end(), {static_cast<double>(r.mover), static_cast<double>(r.kind), leg.s_min(r), lo, hi});
                }
                size_t n = leg.regions.size();
                return owned(std::move(flat), {n, 5});
            },
            "ax"_a, "ay"_a, "bx"_a, "by"_a, "t_from"_a,
            "The leg's regions as rows (mover, kind 0 polygon / 1 band / 2 ellipse, smallest arc length, "
            "first time, last time).")
        .def(
            "tune_velocity",
            [](const detour::Movers& mv, const Points& polyline, double speed, double tol, double seconds) {
                std::vector<V2> path = as_points(polyline);
                if (path.empty()) throw std::invalid_argument("an empty path");
                if (!(speed > 0)) throw std::invalid_argument("speed must be positive");
                detour::TuneResult r;
                {
                    nb::gil_scoped_release release;
                    detour::Deadline deadline(seconds);
                    r = detour::tune_velocity(path, mv, speed, tol, deadline);
                }
                if (r.status == detour::TuneResult::expired) throw KernelTimeout("velocity tuning ran out of time");
                return nb::make_tuple(static_cast<int>(r.status), rows_array(r.rows), waits_array(r.waits),
                                      nb::make_tuple(r.blocked_at.x, r.blocked_at.y), r.blocked_by, r.start_never_free);
            },
            "polyline"_a, "speed"_a, "tol"_a, "seconds"_a,
            "(status 0 found / 1 blocked, rows (m, 3), waits (k, 5), blocked point, blocking mover, start "
            "never free).")
        .def(
            "timeline_conflict",
            [](const detour::Movers& mv, const Rows3& rows) {
                std::vector<detour::Row> rs = as_rows(rows);
                std::pair<int32_t, double> r;
                {
                    nb::gil_scoped_release release;
                    r = detour::timeline_conflict(rs, mv);
                }
                return r;
            },
            "rows"_a, "(mover, time) of the first entry of timed rows into a moving envelope; mover -1: none.");
}
