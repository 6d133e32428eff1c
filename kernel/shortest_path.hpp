// The shortest path from a start to a goal around the prepared map's obstacles.
#pragma once

#include <cstdint>
#include <vector>

#include "static_map.hpp"

namespace detour {

enum class PathStatus : int { found = 0, no_path = 1, expired = 2, outside_workspace = 3 };

struct PathResult {
    PathStatus status = PathStatus::no_path;
    std::vector<V2> points;  // start, the tangent points and circumscribed arcs, goal
    double length = 0;       // of the true path (segments and arcs), a lower bound of the polyline's
    uint64_t expansions = 0, pushes = 0, checks = 0;
};

// A* over tangent points (see shortest_path.cpp). Releases nothing, locks nothing: `m` is only
// read, so calls on one map may run in parallel.
PathResult shortest_path(const StaticMap& m, V2 start, V2 goal, Deadline& deadline);

}  // namespace detour
