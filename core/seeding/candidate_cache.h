// Streamlines traced as seeding candidates but not inserted, kept by seed position in a k-d
// tree (nanoflann) so that a voxel that comes up again reuses its line instead of retracing.
// Depends on nanoflann (header only) and core/streamline/streamline.h.
#pragma once

#include <cstddef>
#include <memory>
#include <vector>

#include "core/math/vec3.h"
#include "core/streamline/streamline.h"

namespace tracevol {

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
    long add(Streamline line);
    const Streamline& line(long id) const { return lines_[id]; }
    // Removes a line (it was inserted, or its seed is no longer a candidate).
    void remove(long id);

    std::size_t size() const { return live_; }

private:
    struct Index;
    double radius_;
    std::vector<Streamline> lines_;
    std::vector<bool> removed_;
    std::size_t live_ = 0;
    std::unique_ptr<Index> index_;
};

}  // namespace tracevol
