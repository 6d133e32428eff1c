// Timing along fixed geometric paths among moving obstacles: safe intervals, stopping chains and
// velocity tuning (path–velocity decomposition, Kant & Zucker 1986).
//
// The robot moves at exactly its speed or stands still. Along a polyline, the stopping points are
// its vertices and, for every forbidden region (moving.hpp), the point just before the region
// begins: an optimal stop-and-go timing only needs to wait where a region would otherwise be
// entered. Standing at a point is allowed on its safe intervals (the closed complement of the
// forbidden open intervals); a full-speed hop to the next stopping point is allowed for the
// departure times outside every region's departure window. A Dijkstra over (stopping point, safe
// interval) states by arrival time — safe interval path planning on a chain (Phillips & Likhachev
// 2011) — gives the earliest arrival. Every step is closed-form: no time steps anywhere.
#pragma once

#include <cstdint>
#include <memory_resource>
#include <tuple>
#include <utility>
#include <vector>

#include "moving.hpp"

namespace detour {

// Latest time (s, about four months) a plan may use: beyond it float64 loses the sub-micrometre
// resolution timing needs, and an obstacle that clears a path only then has parked for good.
constexpr double kHorizon = 1e7;

// An open forbidden interval of time and the mover behind it.
struct Window {
    double lo, hi;
    int32_t mover;
};

// A closed safe interval and the mover that ended the wait before it (-1 for the first).
struct SafeInterval {
    double lo, hi;
    int32_t blame;
};

// Union of open intervals, sorted; touching intervals stay separate (their common end is free).
std::vector<Window> merge_windows(std::vector<Window> w);
void merge_windows_in_place(std::vector<Window>& w);
// Closed safe intervals from t_from on (complement of `forbidden`).
std::vector<SafeInterval> safe_intervals(std::vector<Window> forbidden, double t_from);
// The safe intervals of standing at p.
std::vector<SafeInterval> standing_safe(const Movers& movers, V2 p, double t_from);
struct ChainScratch;
// The same with a caller's buffers (see ChainScratch).
std::vector<SafeInterval> standing_safe(const Movers& movers, V2 p, double t_from, ChainScratch& scratch);

// A view of safe intervals held elsewhere (a graph's vertex, or a chain's own).
struct Intervals {
    const SafeInterval* p = nullptr;
    size_t n = 0;
    size_t size() const { return n; }
    const SafeInterval& operator[](size_t k) const { return p[k]; }
    const SafeInterval* begin() const { return p; }
    const SafeInterval* end() const { return p + n; }
};

// Stopping points along a polyline and what forbids standing at them and hopping between them.
//
// Its storage comes from a memory resource: a search that builds thousands of chains and keeps
// them to its end gives them an arena (std::pmr::monotonic_buffer_resource), so that a chain's
// dozen small vectors cost a pointer bump each rather than malloc and free (18 % of the search's
// instructions on paper-dynamic before, much of it glibc consolidating its bins).
struct Chain {
    using allocator_type = std::pmr::polymorphic_allocator<std::byte>;
    std::pmr::vector<V2> pts;
    std::pmr::vector<double> s;
    std::pmr::vector<std::pmr::vector<Window>> windows;  // of the hop j -> j + 1
    std::pmr::vector<uint8_t> vertex;                    // is point j a vertex of the polyline?

    // The safe intervals of standing at point j: the caller's own for the end points it gave
    // (a search's vertices have theirs already: no copy per edge), else the chain's.
    Intervals safe(size_t j) const { return safe_at[j]; }
    std::pmr::vector<Intervals> safe_at;
    std::pmr::vector<std::pmr::vector<SafeInterval>> own;  // sized once: safe_at points into it (a move keeps that)

    explicit Chain(allocator_type a = {}) : pts(a), s(a), windows(a), vertex(a), safe_at(a), own(a) {}
    Chain(Chain&&) = default;
    Chain& operator=(Chain&&) = delete;  // would copy between two resources; nothing needs it
    Chain(const Chain&) = delete;        // a copy's safe_at would point into the original
    Chain& operator=(const Chain&) = delete;
};

// Buffers a caller building many chains reuses from one to the next (a search keeps one): passed
// in rather than kept per thread, since in a shared library every use of a thread_local calls
// __tls_get_addr (5 % of paper-dynamic's search when they were).
struct ChainScratch {
    std::vector<double> cuts;
    std::vector<std::pair<int64_t, double>> groups;
    LegRegions leg;
    std::vector<Window> hop, forbidden;
    std::vector<Movers::Interval> raw;
    using Open = std::tuple<double, int32_t, int32_t, int32_t, double, int32_t>;  // arrival, j, k, parent, dep, blame
    std::vector<Open> open;  // search_chain's heap
};

// `first_safe` / `last_safe`: the safe intervals of the polyline's end points when the caller
// has them (a search whose edges share vertices), else null; the chain refers to them, so they
// must outlive it.
Chain build_chain(const std::vector<V2>& polyline, const Movers& movers, double speed, double tol, double t_from,
                  Deadline& deadline, const std::vector<SafeInterval>* first_safe = nullptr,
                  const std::vector<SafeInterval>* last_safe = nullptr,
                  std::pmr::memory_resource* memory = std::pmr::get_default_resource(),
                  ChainScratch* scratch = nullptr);

// Earliest arrival at stopping point j within its safe interval k.
struct ChainLabel {
    double arrival;
    int32_t j, k;
    int32_t parent;    // label index, -1 at the start
    double departure;  // from the parent point
    int32_t blame;     // the mover that made the robot wait at the parent, if it waited
};

struct ChainSearch {
    using allocator_type = std::pmr::polymorphic_allocator<std::byte>;
    std::pmr::vector<ChainLabel> labels;
    std::pmr::vector<int32_t> index;  // (j, k) -> label, -1 when unreached; row j starts at base[j]
    std::pmr::vector<int32_t> base;
    int32_t at(int32_t j, int32_t k) const { return index[base[j] + k]; }

    explicit ChainSearch(allocator_type a = {}) : labels(a), index(a), base(a) {}
    ChainSearch(ChainSearch&&) = default;
    ChainSearch& operator=(ChainSearch&&) = delete;
};

// Labels of every reachable state; the robot is at point 0 at t_start and may stand there until
// start_latest (the end of its safe interval when larger).
ChainSearch search_chain(const Chain& chain, double speed, double t_start, double start_latest, Deadline& deadline);
// The same into `out`, whose storage (from its own resource) is reused: a search that drops most
// of its chain searches fills one again and again rather than growing its arena by each.
void search_chain(ChainSearch& out, const Chain& chain, double speed, double t_start, double start_latest,
                  Deadline& deadline, ChainScratch* scratch = nullptr);

// A wait of a plan: where, from when, how long, for which mover (-1: none to blame).
struct TimedWait {
    V2 p;
    double t, duration;
    int32_t mover;
};

struct Row {
    double x, y, t;
};

// Rows (x, y, t) and waits of the chain timing ending in label `end`.
void trace_chain(const ChainSearch& search, int32_t end, const Chain& chain, std::vector<Row>& rows,
                 std::vector<TimedWait>& waits);
// Drop stopping points where the robot neither waits nor turns.
std::vector<Row> compact(const std::vector<Row>& rows);

struct TuneResult {
    enum Status : int { found = 0, blocked = 1, expired = 2 } status = blocked;
    std::vector<Row> rows;
    std::vector<TimedWait> waits;
    V2 blocked_at;            // farthest stopping point reached, when blocked
    int32_t blocked_by = -1;  // the mover blocking the hop after it
    bool start_never_free = false;
};

// Earliest-arrival stop-and-go timing of `polyline` among `movers`.
TuneResult tune_velocity(const std::vector<V2>& polyline, const Movers& movers, double speed, double tol,
                         Deadline& deadline);

// The first (mover, time) at which timed rows enter a moving envelope; mover -1 if none.
std::pair<int32_t, double> timeline_conflict(const std::vector<Row>& rows, const Movers& movers);

// Corners of the bounds (grown by margin) of the movers that meet `path`, at the instants they
// meet it (first, middle and last), at their knots and at time 0: where a robot can step aside
// from an obstacle that comes along or parks on its path. `trail` (if given) gets the corners at
// the instants between, every half of the mover's size: waiting places beside the band it sweeps,
// as close to a narrow passage as is free.
std::vector<V2> side_step_points(const std::vector<V2>& path, const Movers& movers, double margin,
                                 std::vector<V2>* trail = nullptr);

}  // namespace detour
