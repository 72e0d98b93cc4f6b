#include "core/seeding/candidate_cache.h"

// nanoflann 1.4's dynamic index copies a tree whose bounding box GCC 12 cannot prove set.
#pragma GCC diagnostic ignored "-Wmaybe-uninitialized"
#include <nanoflann.hpp>

namespace tracevol {

namespace {

// nanoflann's view of the seeds.
struct SeedCloud {
    const std::vector<CandidatePath>* lines = nullptr;
    std::size_t kdtree_get_point_count() const { return lines->size(); }
    double kdtree_get_pt(std::size_t i, std::size_t dim) const {
        return (*lines)[i].seed[int(dim)];
    }
    template <class Box>
    bool kdtree_get_bbox(Box&) const {
        return false;
    }
};

using Tree =
    nanoflann::KDTreeSingleIndexDynamicAdaptor<nanoflann::L2_Simple_Adaptor<double, SeedCloud>,
                                               SeedCloud, 3, std::size_t>;

}  // namespace

struct CandidateCache::Index {
    SeedCloud cloud;
    Tree tree;
    explicit Index(const std::vector<CandidatePath>* lines)
        : cloud{lines}, tree(3, cloud, nanoflann::KDTreeSingleIndexAdaptorParams(16)) {}
};

CandidateCache::CandidateCache(double radius)
    : radius_(radius), index_(std::make_unique<Index>(&lines_)) {}

CandidateCache::~CandidateCache() = default;

long CandidateCache::find(const Vec3& p) const {
    if (live_ == 0) return -1;
    std::vector<std::pair<std::size_t, double>> matches;
    nanoflann::RadiusResultSet<double, std::size_t> result(radius_ * radius_, matches);
    const double q[3] = {p.x, p.y, p.z};
    index_->tree.findNeighbors(result, q, nanoflann::SearchParams());
    long best = -1;
    double best_d = 0;
    for (const auto& [id, d2] : matches) {
        if (removed_[id]) continue;
        if (best < 0 || d2 < best_d || (d2 == best_d && long(id) < best)) {
            best = long(id);
            best_d = d2;
        }
    }
    return best;
}

CandidatePath CandidatePath::of(const Streamline& line) {
    CandidatePath c;
    c.seed = line.seed;
    c.positions.reserve(line.points.size());
    c.arc_lengths.reserve(line.points.size());
    for (const StreamlinePoint& p : line.points) {
        c.positions.push_back(p.position);
        c.arc_lengths.push_back(p.arc_length);
    }
    return c;
}

long CandidateCache::add(CandidatePath line) {
    lines_.push_back(std::move(line));
    removed_.push_back(false);
    ++live_;
    const std::size_t id = lines_.size() - 1;
    index_->tree.addPoints(id, id);
    return long(id);
}

void CandidateCache::remove(long id) {
    if (removed_[id]) return;
    removed_[id] = true;
    --live_;
    index_->tree.removePoint(std::size_t(id));
    // The points stay (ids are stable); the geometry is no longer needed.
    lines_[id] = CandidatePath{lines_[id].seed, {}, {}};
}

}  // namespace tracevol
