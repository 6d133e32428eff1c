// A small open-addressing hash map from 64-bit keys, for a search's per-query bookkeeping.
//
// A static query on a small map settles a few dozen edges and bands: std::unordered_map spent a
// third of its instructions allocating nodes and bucket arrays. This one keeps keys and values in
// two flat arrays (linear probing, at most half full), allocates only when it doubles, and never
// erases (a query's tables only grow). A value's address is stable until the next insertion.
#pragma once

#include <cstdint>
#include <vector>

namespace detour {

template <class V>
class FlatMap {
  public:
    explicit FlatMap(size_t capacity = 64) { rehash(capacity < 8 ? 8 : capacity); }

    // The value at `key`, or nullptr.
    V* find(uint64_t key) {
        for (size_t i = slot(key);; i = (i + 1) & mask_) {
            if (keys_[i] == key) return &values_[i];
            if (keys_[i] == kEmpty) return nullptr;
        }
    }
    bool contains(uint64_t key) { return find(key) != nullptr; }
    // The value at `key`, value-initialised when new.
    V& operator[](uint64_t key) {
        if (2 * (size_ + 1) > keys_.size()) rehash(2 * keys_.size());
        size_t i = slot(key);
        for (; keys_[i] != kEmpty; i = (i + 1) & mask_)
            if (keys_[i] == key) return values_[i];
        keys_[i] = key;
        ++size_;
        return values_[i];
    }
    size_t size() const { return size_; }

  private:
    static constexpr uint64_t kEmpty = ~uint64_t{0};  // no key of a search is all ones
    size_t slot(uint64_t key) const {
        key ^= key >> 33;  // a mix (murmur's finaliser), as search keys are structured
        key *= 0xff51afd7ed558ccdULL;
        key ^= key >> 33;
        return static_cast<size_t>(key) & mask_;
    }
    void rehash(size_t capacity) {
        std::vector<uint64_t> keys(capacity, kEmpty);
        std::vector<V> values(capacity);
        mask_ = capacity - 1;
        for (size_t j = 0; j < keys_.size(); ++j) {
            if (keys_[j] == kEmpty) continue;
            size_t i = slot(keys_[j]);
            while (keys[i] != kEmpty) i = (i + 1) & mask_;
            keys[i] = keys_[j];
            values[i] = std::move(values_[j]);
        }
        keys_.swap(keys);
        values_.swap(values);
    }

    std::vector<uint64_t> keys_;
    std::vector<V> values_;
    size_t mask_ = 0;
    size_t size_ = 0;
};

}  // namespace detour
