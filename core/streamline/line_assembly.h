// Private to core/streamline: a whole line from its two half-lines (stitch, shared by the
// streamline tracer, tracer.cpp, and the pathline tracer, pathline.cpp), and the batch drivers
// that trace seeds in parallel line by line (with and without a StageControl) for streamlines;
// pathlines walk their batch interval by interval instead (pathline.h). Depends on
// integrator.h and core/util/parallel.h.
#pragma once

#include <atomic>
#include <utility>
#include <vector>

#include "core/streamline/integrator.h"
#include "core/streamline/streamline.h"
#include "core/util/parallel.h"
#include "core/util/stage_control.h"

namespace tracevol::assembly {

// Fills *line from the halves `direction` traced (points, arc length from the backward end,
// l, reasons, counts, and times where the halves carry them), the up vectors aside. False,
// with *line holding no points, when `control` refuses the points' bytes.
bool stitch(const HalfLine& back, const HalfLine& fwd, Direction direction,
            const StageControl* control, Streamline* line);

// One line from `seed`: half(sign, control) integrates a half-line (sign -1 backward, +1
// forward) and up(line) fills the up vectors. *status says whether `control` stopped it (the
// line is then empty, and nothing stays charged for it).
template <class Half, class Up>
Streamline trace_one(const Vec3& seed, Direction direction, const StageControl* control,
                     StageStatus* status, Half&& half, Up&& up) {
    Streamline line;
    line.seed = seed;
    HalfLine back, fwd;
    struct Release {  // the half-lines' scratch, once they are gone
        const StageControl* control;
        const HalfLine &back, &fwd;
        ~Release() {
            if (control) control->release(back.charged + fwd.charged);
        }
    } release{control, back, fwd};
    *status = StageStatus::Done;
    if (direction != Direction::Forward) back = half(-1.0, control);
    if (back.status == StageStatus::Done && direction != Direction::Backward)
        fwd = half(+1.0, control);
    if (back.status != StageStatus::Done || fwd.status != StageStatus::Done) {
        *status = back.status != StageStatus::Done ? back.status : fwd.status;
        return {};
    }
    if (!stitch(back, fwd, direction, control, &line)) {
        *status = StageStatus::OverBudget;
        return {};
    }
    if (!line.points.empty()) up(line);
    return line;
}

// One line per seed, in seed order, whatever the thread count; one(seed, control, &status)
// traces a line.
template <class One>
std::vector<Streamline> trace_all(const std::vector<Vec3>& seeds, int threads, One&& one) {
    std::vector<Streamline> lines(seeds.size());
    parallel_for(seeds.size(), threads, [&](std::size_t begin, std::size_t end) {
        StageStatus s;
        for (std::size_t i = begin; i < end; ++i) lines[i] = one(seeds[i], nullptr, &s);
    });
    return lines;
}

// The same under `control`, each finished line handed to take(i, std::move(line)) on the
// thread that traced it: the batch stops within a few lines per thread of a cancel or a refused
// charge, and the lines not yet traced then never reach take.
template <class One, class Take>
StageStatus trace_each(const std::vector<Vec3>& seeds, int threads, const StageControl& control,
                       One&& one, Take&& take) {
    // The first stop wins; the other threads see it before their next line.
    std::atomic<int> stop{int(StageStatus::Done)};
    parallel_for(seeds.size(), threads, [&](std::size_t begin, std::size_t end) {
        for (std::size_t i = begin; i < end; ++i) {
            if (stop.load(std::memory_order_relaxed) != int(StageStatus::Done)) return;
            if (control.cancelled()) {
                stop = int(StageStatus::Cancelled);
                return;
            }
            StageStatus s;
            Streamline line = one(seeds[i], &control, &s);
            if (s != StageStatus::Done) {
                int done = int(StageStatus::Done);
                stop.compare_exchange_strong(done, int(s));
                return;
            }
            take(i, std::move(line));
        }
    });
    return StageStatus(stop.load());
}

// trace_each into *lines, in seed order; *lines is incomplete unless Done is returned.
template <class One>
StageStatus trace_all(const std::vector<Vec3>& seeds, int threads, const StageControl& control,
                      std::vector<Streamline>* lines, One&& one) {
    lines->assign(seeds.size(), Streamline{});
    return trace_each(seeds, threads, control, std::forward<One>(one),
                      [lines](std::size_t i, Streamline&& line) { (*lines)[i] = std::move(line); });
}

}  // namespace tracevol::assembly
