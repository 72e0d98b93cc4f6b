// Streamlines traced as seeding candidates but not inserted, kept by seed position in a k-d
// tree (nanoflann) so that a voxel that comes up again reuses its line instead of retracing;
// of each only what scoring reads (CandidatePath). Depends on nanoflann (header only) and
// core/streamline/streamline.h.
#pragma once

#include <cstddef>
#include <cstdint>
#include <memory>
#include <vector>

#include "core/math/vec3.h"
#include "core/streamline/streamline.h"

namespace tracevol {

// What the seeding loop keeps of a candidate line: its seed and its points' positions and arc
// lengths, 32 bytes a point where a Streamline holds 88 (the line inserted is traced again,
// whole: the same seed and options give the same points).
struct CandidatePath {
    Vec3 seed;
    std::vector<Vec3> positions;
    std::vector<double> arc_lengths;  // from the line's first point, as in the Streamline

    static CandidatePath of(const Streamline& line);
    std::size_t size() const { return positions.size(); }
    double length() const { return arc_lengths.empty() ? 0.0 : arc_lengths.back(); }
    // What it holds, as charged to a budget.
    std::uint64_t bytes() const {
        return std::uint64_t(positions.size()) * (sizeof(Vec3) + sizeof(double));
    }
};

class CandidateCache {
public:
    // A lookup reuses a cached line whose seed lies within `radius` (world units) of the query.
    explicit CandidateCache(double radius);
    ~CandidateCache();
    CandidateCache(const CandidateCache&) = delete;
    CandidateCache& operator=(const CandidateCache&) = delete;

    // The id of the cached line nearest to p within the radius (ties: lowest id), or -1.
    long find(const Vec3& p) const;
    // Stores a line (seeded at line.seed) and returns its id.
    long add(CandidatePath line);
    const CandidatePath& line(long id) const { return lines_[id]; }
    // Removes a line (it was inserted, or its seed is no longer a candidate).
    void remove(long id);

    std::size_t size() const { return live_; }

private:
    struct Index;
    double radius_;
    std::vector<CandidatePath> lines_;
    std::vector<bool> removed_;
    std::size_t live_ = 0;
    std::unique_ptr<Index> index_;
};

}  // namespace tracevol
