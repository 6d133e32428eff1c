// The Python face of the kernel (module planner._kernel), bound with nanobind.
//
// Arrays come in as float64 numpy arrays and are copied into the map, so the map owns its data
// and never changes after it is built; the GIL is released while the kernel works, so queries on
// one map from several threads run in parallel. A deadline (seconds from the call, inf for none)
// is checked inside; on expiry the call raises KernelTimeout and returns nothing late.
#include <nanobind/nanobind.h>
#include <nanobind/ndarray.h>
#include <nanobind/stl/tuple.h>
#include <nanobind/stl/unique_ptr.h>

#include <memory>
#include <stdexcept>

#include "arcs.hpp"
#include "shortest_path.hpp"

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
                                         double safety, double tol, nb::object workspace, double seconds) {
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
            out = std::make_unique<detour::StaticMap>(verts, offs, ds, safety, tol, has_ws, ws, deadline);
        } catch (const detour::Expired&) {
            expired = true;
        }
    }
    if (expired) throw KernelTimeout("preparing the map ran out of time");
    return out;
}

}  // namespace

NB_MODULE(_kernel, m) {
    m.doc() = "Detour's compiled planning kernel (see kernel/ in the source tree).";
    nb::exception<KernelTimeout>(m, "KernelTimeout", PyExc_TimeoutError);
    m.attr("ARC_STEP") = detour::kArcStep;

    nb::class_<detour::StaticMap>(m, "StaticMap")
        .def_static("build", &build, "vertices"_a, "offsets"_a, "discs"_a, "safety"_a, "tol"_a,
                    "workspace"_a.none(), "seconds"_a,
                    "Prepare polygons (CCW vertices, concatenated; offsets) and discs (x, y, r).")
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
            "x"_a, "y"_a, "cap"_a, "Distance from (x, y) to the nearest obstacle, at most cap.");
}
