// Earliest arrival over a visibility graph among moving obstacles: safe-interval path planning
// (SIPP, Phillips & Likhachev 2011) with stop-and-go edges.
//
// States are (vertex, safe interval). An edge is driven at full speed with optional stops at its
// start and just before each region it crosses (a stopping chain, timing.hpp), so its collision
// windows with every mover are exact. A* on arrival time with the admissible heuristic
// |p - goal| / speed, expanding each state once: the earliest arrival over the graph.
//
// The graph: start, goal, the static map's standing points (each node circle circumscribed, so
// the robot may stand on them) joined by free segments tangent at both ends, and side-step
// points and trail points (timing.hpp) offered to each expansion by nearness, each kind apart (so
// the trail adds to what the side-step points offer and never crowds it out). Optimal among plans that bend at
// those vertices and stop at chain stopping points; time-optimal planning among moving obstacles
// is NP-hard in the plane, so no planner of this speed does better in general.
#pragma once

#include <cstdint>
#include <vector>

#include "static_map.hpp"
#include "timing.hpp"

namespace detour {

struct StandingPoints {
    std::vector<V2> p, ein, eout;  // point, and the directions of the polyline's sides there
};

// The map's standing points: each node circle's arc circumscribed in steps of at most `step`
// radians, at the middle of each step, with the directions of the polyline's sides there (a
// point robot's corner: the corner and its edges); the corners first, then the arcs, node by
// node; only those free of the static obstacles (point_free).
StandingPoints standing_points(const StaticMap& map, double step);

struct TimedSearchInput {
    V2 start, goal;
    double speed, tol;
    double upper = kInf;  // prune states that cannot arrive before this (a plan in hand)
    uint64_t max_expansions = 0;
    std::vector<V2> extra;  // side-step points
    std::vector<V2> trail;  // waiting places along the movers' bands (side_step_points' trail)
};

struct TimedSearchResult {
    enum Status : int { found = 0, no_path = 1, expired = 2, capped = 3, start_blocked = 4 } status = no_path;
    std::vector<Row> rows;
    std::vector<TimedWait> waits;
    uint64_t expansions = 0, graph_vertices = 0, chains = 0, edges = 0;  // edges: chain searches run
};

TimedSearchResult timed_search(const StaticMap& map, const StandingPoints& standing, const Movers& movers,
                               const TimedSearchInput& in, Deadline& deadline);

}  // namespace detour
