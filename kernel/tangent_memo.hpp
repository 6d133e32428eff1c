// What the shortest-path search works out about a map alone, kept for the map's later queries.
//
// A search expanding a circle gathers, band by band of the node grid, the tangent segments that
// leave it towards other circles (less those its reach proves blocked: StaticMap::reach), and
// tests some of them for obstacles (shortest_path.cpp). Both
// depend on the map only (the circles, the obstacles, the workspace), never on the start or the
// goal, so they are worth keeping: a robot asks one map many times, a fleet asks it once per robot
// and per attempt. A band is computed by the first query that needs it and then shared; so is
// each tangent's "is its segment free", settled by whichever query first tests it.
//
// Many threads may query one map at once. A band is published whole, once, by an atomic
// compare-and-swap (a query that loses the race keeps using its own copy, identical); the
// free-or-blocked state of a tangent is one atomic byte (two queries testing it at once agree).
// Nothing is ever changed or freed while the map lives, so readers need no lock.
//
// The memo's size is bounded (`budget` bytes, fixed when the map is built and counted in its
// size): once full, a band is computed per query, as without a memo. A query's result does not
// depend on what the memo holds.
#pragma once

#include <algorithm>
#include <array>
#include <atomic>
#include <cmath>
#include <bitset>
#include <cstdint>
#include <memory>
#include <vector>

#include "geometry.hpp"

namespace detour {

// The full turn cut into K equal sectors of directions: sector s holds the directions at angles
// [-pi + s w, -pi + (s + 1) w], w = 2 pi / K.
template <int K>
struct Sectors {
    static constexpr int kCount = K;
    // The unit directions at the sectors' edges, K + 1 of them (the last is the first).
    static const V2* edges() {
        static const auto e = [] {
            std::array<V2, K + 1> out{};
            for (int s = 0; s <= K; ++s) {
                double a = -M_PI + s * (kTwoPi / K);
                out[s] = {std::cos(a), std::sin(a)};
            }
            return out;
        }();
        return e.data();
    }
    static int of(V2 d) {
        int s = static_cast<int>((std::atan2(d.y, d.x) + M_PI) * (K / kTwoPi));
        return std::clamp(s, 0, K - 1);
    }
};

// How far a free tangent can run from one node circle wrapped one way, by the direction it
// leaves in: a tangent leaving in sector s longer than `d[s]` is blocked (or would end outside
// the map; 0 where a corner's cone lets none leave). Upper bounds only, worked out by
// StaticMap::reach.
struct Reach {
    using Sector = Sectors<512>;
    static constexpr int kSectors = Sector::kCount;
    double d[kSectors];
    double longest = 0;  // the largest d[s]
    double walked = -1;  // how far out the obstacles are looked at (-1: not yet)
};

// A tangent segment from a node circle to node `to`, wrapped `sigma`, reaching it at `arr` after
// `len`. (Its direction and departure point are worked out again when a search takes it: few are.)
struct Tangent {
    int32_t to;
    int8_t sigma;
    V2 arr;
    double len;
};

enum : uint8_t { kSegmentUnknown = 0, kSegmentFree = 1, kSegmentBlocked = 2 };

// One band of one circle's tangents and, for each, the state of its segment. The tangents are
// grouped by the direction they leave in, `kSectors` equal sectors of the full turn (sector s
// holds directions at angles [-pi + s w, -pi + (s + 1) w], w = 2 pi / kSectors): a query bounds a
// sector's lengths to its goal before it looks at any of them.
struct TangentBand {
    using Sector = Sectors<16>;
    static constexpr int kSectors = Sector::kCount;
    std::vector<Tangent> tangents;      // by sector, in the grid walk's order within each
    int32_t sector_start[kSectors + 1];  // sector s: [sector_start[s], sector_start[s + 1])
    std::unique_ptr<std::atomic<uint8_t>[]> state;
    // The directions (sectors of a Reach) in which a free tangent of the circle may be long
    // enough for the next band, by the reach this band was gathered with: the next band is
    // looked for only through them (none: never).
    std::bitset<Reach::kSectors> onward = std::bitset<Reach::kSectors>().set();

    // Takes the tangents found (each with the sector of its direction) and groups them.
    void seal(const std::vector<Tangent>& found, const std::vector<uint8_t>& sector) {
        int32_t count[kSectors] = {};
        for (uint8_t s : sector) ++count[s];
        sector_start[0] = 0;
        for (int s = 0; s < kSectors; ++s) sector_start[s + 1] = sector_start[s] + count[s];
        tangents.resize(found.size());
        int32_t fill[kSectors];
        std::copy(sector_start, sector_start + kSectors, fill);
        for (size_t k = 0; k < found.size(); ++k) tangents[fill[sector[k]]++] = found[k];
        state.reset(new std::atomic<uint8_t>[tangents.size()]);
        for (size_t k = 0; k < tangents.size(); ++k) state[k].store(kSegmentUnknown, std::memory_order_relaxed);
    }
    size_t bytes() const { return sizeof(*this) + tangents.capacity() * sizeof(Tangent) + tangents.size(); }
};

class TangentMemo {
  public:
    static constexpr int kMaxBands = 32;  // bands grow as powers of two: 32 cover any grid

    TangentMemo() = default;
    TangentMemo(const TangentMemo&) = delete;
    TangentMemo& operator=(const TangentMemo&) = delete;
    ~TangentMemo() {
        for (size_t v = 0; v < nodes_; ++v) delete nodes_slots_[v].load(std::memory_order_relaxed);
    }

    // Called once, by the map's constructor, before any query.
    void reset(size_t nodes, size_t budget) {
        nodes_ = nodes;
        budget_ = budget;
        nodes_slots_.reset(new std::atomic<Slots*>[nodes]);
        for (size_t v = 0; v < nodes; ++v) nodes_slots_[v].store(nullptr, std::memory_order_relaxed);
    }

    // The band kept for circle v wrapped sigma, or nullptr.
    const TangentBand* find(int32_t v, int sigma, int band) const {
        const Slots* s = nodes_slots_[v].load(std::memory_order_acquire);
        return s ? s->band[slot(sigma, band)].load(std::memory_order_acquire) : nullptr;
    }

    // Keeps `band` (sealed) for every later query and returns what is kept: `band` itself (taken
    // from the caller), or the band another query kept first (the caller's is then left with
    // it). nullptr when the budget is spent: the caller keeps its band for itself.
    const TangentBand* keep(int32_t v, int sigma, int b, std::unique_ptr<TangentBand>& band) {
        Slots* s = nodes_slots_[v].load(std::memory_order_acquire);
        if (!s) {  // the node's slots (2 * kMaxBands pointers) count against the budget too
            if (!spend(sizeof(Slots))) return nullptr;
            auto fresh = std::make_unique<Slots>();
            if (nodes_slots_[v].compare_exchange_strong(s, fresh.get(), std::memory_order_acq_rel)) {
                s = fresh.release();
            } else {
                bytes_.fetch_sub(sizeof(Slots), std::memory_order_relaxed);
            }
        }
        size_t need = band->bytes();
        if (!spend(need)) return nullptr;
        const TangentBand* expected = nullptr;
        std::atomic<const TangentBand*>& at = s->band[slot(sigma, b)];
        if (at.compare_exchange_strong(expected, band.get(), std::memory_order_acq_rel)) return band.release();
        bytes_.fetch_sub(need, std::memory_order_relaxed);
        return expected;
    }

    size_t budget() const { return budget_; }
    size_t bytes() const { return bytes_.load(std::memory_order_relaxed); }

  private:
    struct Slots {
        std::atomic<const TangentBand*> band[2 * kMaxBands];
        Slots() {
            for (auto& b : band) b.store(nullptr, std::memory_order_relaxed);
        }
        ~Slots() {
            for (auto& b : band) delete b.load(std::memory_order_relaxed);
        }
    };
    static int slot(int sigma, int band) { return 2 * band + (sigma > 0); }
    bool spend(size_t n) {
        if (bytes_.fetch_add(n, std::memory_order_relaxed) + n <= budget_) return true;
        bytes_.fetch_sub(n, std::memory_order_relaxed);
        return false;
    }

    size_t nodes_ = 0, budget_ = 0;
    std::unique_ptr<std::atomic<Slots*>[]> nodes_slots_;
    std::atomic<size_t> bytes_{0};
};

}  // namespace detour
