#pragma once
// Disjoint sets over 0 .. n-1 with path halving. The smaller id is always the root, so the partition and the
// representatives do not depend on the order of unions.
#include <cstdint>
#include <numeric>
#include <utility>
#include <vector>

namespace rangequad {

class UnionFind {
public:
    explicit UnionFind(size_t n) : parent_(n) { std::iota(parent_.begin(), parent_.end(), uint32_t(0)); }
    uint32_t find(uint32_t x) {
        while (parent_[x] != x) x = parent_[x] = parent_[parent_[x]];
        return x;
    }
    bool unite(uint32_t a, uint32_t b) {
        a = find(a), b = find(b);
        if (a == b) return false;
        if (a < b) std::swap(a, b);
        parent_[a] = b;
        return true;
    }
    size_t size() const { return parent_.size(); }

private:
    std::vector<uint32_t> parent_;
};

}  // namespace rangequad
