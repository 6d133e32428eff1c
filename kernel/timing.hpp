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

// Stopping points along a polyline and what forbids standing at them and hopping between them.
struct Chain {
    std::vector<V2> pts;
    std::vector<double> s;
    std::vector<std::vector<Window>> windows;  // of the hop j -> j + 1
    std::vector<uint8_t> vertex;               // is point j a vertex of the polyline?

    // The safe intervals of standing at point j: the caller's own for the end points it gave
    // (a search's vertices have theirs already: no copy per edge), else the chain's.
    const std::vector<SafeInterval>& safe(size_t j) const { return *safe_at[j]; }
    std::vector<const std::vector<SafeInterval>*> safe_at;
    std::vector<std::vector<SafeInterval>> own;  // sized once: safe_at points into it (a move keeps that)

    Chain() = default;
    Chain(Chain&&) = default;
    Chain& operator=(Chain&&) = default;
    Chain(const Chain&) = delete;  // a copy's safe_at would point into the original
    Chain& operator=(const Chain&) = delete;
};

// `first_safe` / `last_safe`: the safe intervals of the polyline's end points when the caller
// has them (a search whose edges share vertices), else null; the chain refers to them, so they
// must outlive it.
Chain build_chain(const std::vector<V2>& polyline, const Movers& movers, double speed, double tol, double t_from,
                  Deadline& deadline, const std::vector<SafeInterval>* first_safe = nullptr,
                  const std::vector<SafeInterval>* last_safe = nullptr);

// Earliest arrival at stopping point j within its safe interval k.
struct ChainLabel {
    double arrival;
    int32_t j, k;
    int32_t parent;    // label index, -1 at the start
    double departure;  // from the parent point
    int32_t blame;     // the mover that made the robot wait at the parent, if it waited
};

struct ChainSearch {
    std::vector<ChainLabel> labels;
    std::vector<int32_t> index;  // (j, k) -> label, -1 when unreached; row j starts at base[j]
    std::vector<int32_t> base;
    int32_t at(int32_t j, int32_t k) const { return index[base[j] + k]; }
};

// Labels of every reachable state; the robot is at point 0 at t_start and may stand there until
// start_latest (the end of its safe interval when larger).
ChainSearch search_chain(const Chain& chain, double speed, double t_start, double start_latest, Deadline& deadline);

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
