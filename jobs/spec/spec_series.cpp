// resolve_field_series and animation_frame_times (spec_json.h): a series' steps found on disk,
// and the frames' times that animation.time asks for.
#include <algorithm>
#include <charconv>
#include <cmath>

#include "core/util/error.h"
#include "jobs/spec/spec_json.h"

namespace tracevol {

namespace {

std::string num(double v) {
    if (v == std::floor(v) && std::fabs(v) < 1e15) return std::to_string(static_cast<long long>(v));
    char buf[32];
    const auto r = std::to_chars(buf, buf + sizeof buf, v);
    return std::string(buf, r.ptr);
}

// n frames per piece between consecutive knots, and the last knot.
std::vector<double> frames_between(const std::vector<double>& knots, int n) {
    std::vector<double> t;
    for (std::size_t k = 0; k + 1 < knots.size(); ++k)
        for (int j = 0; j < n; ++j)
            t.push_back(j == 0 ? knots[k] : knots[k] + (knots[k + 1] - knots[k]) * j / n);
    t.push_back(knots.back());
    return t;
}

}  // namespace

std::vector<double> animation_frame_times(const AnimationSpec& a,
                                          const std::vector<double>& step_times, SpecError* error) {
    if (a.time == TimeMode::None || step_times.empty()) return {};
    if (a.time == TimeMode::Steps) return frames_between(step_times, a.frames_per_step);
    const double lo = step_times.front(), hi = step_times.back();
    std::string range = "[";  // appended: GCC 12 warns falsely (-Wrestrict) on "[" + ...
    range += num(lo);
    range += ", ";
    range += num(hi);
    range += ']';
    if (a.time_from < lo || a.time_from > hi) {
        *error = {"/animation/time/from",
                  num(a.time_from) + " is outside the series' times " + range};
        return {};
    }
    if (a.time_to < lo || a.time_to > hi) {
        *error = {"/animation/time/to", num(a.time_to) + " is outside the series' times " + range};
        return {};
    }
    if (a.frames_given) {
        std::vector<double> t;
        for (int f = 0; f < a.frames; ++f)
            t.push_back(a.frames == 1
                            ? a.time_from
                            : a.time_from + (a.time_to - a.time_from) * f / (a.frames - 1));
        return t;
    }
    std::vector<double> knots{a.time_from};
    for (double s : step_times)
        if (s > a.time_from && s < a.time_to) knots.push_back(s);
    knots.push_back(a.time_to);
    return frames_between(knots, a.frames_per_step);
}

std::vector<SpecError> resolve_field_series(RenderSpec* spec, const std::string& confine_to) {
    FieldSpec& f = spec->field;
    if (!f.is_series()) return {};
    if (f.steps.empty()) {
        try {
            f.steps = find_series_steps(f.series, confine_to);
        } catch (const Error& e) {
            // Times belong to /field/times; a name, a file or a .pvd to the series.
            const bool times = e.context() == "times";
            const std::string ptr = times                                  ? "/field/times"
                                    : f.series.kind == SeriesKind::Builtin ? "/field/source"
                                                                           : "/field/series";
            return {{ptr, times ? e.message() : e.what()}};
        }
        if (f.series.kind != SeriesKind::Builtin) f.source = f.steps.front().source;
    }
    // Pathlines run through the steps' times, from a release inside them.
    const std::optional<double>& t0 = spec->lines.release_time;
    if (spec->lines.source == LinesSource::Pathlines && t0 &&
        !(*t0 >= f.steps.front().time && *t0 <= f.steps.back().time)) {
        return {{"/lines/release_time", num(*t0) + " is outside the series' times [" +
                                            num(f.steps.front().time) + ", " +
                                            num(f.steps.back().time) + "]"}};
    }
    AnimationSpec& a = spec->animation;
    if (!a.animates_time() || !a.frame_times.empty()) return {};
    std::vector<double> times;
    for (const SeriesStep& s : f.steps) times.push_back(s.time);
    SpecError error;
    std::vector<double> frame_times = animation_frame_times(a, times, &error);
    if (!error.message.empty()) return {error};
    if (frame_times.size() > 100000) {
        return {{"/animation/frames_per_step",
                 std::to_string(frame_times.size()) +
                     " frames over the series' steps; an animation has at most 100000"}};
    }
    a.frame_times = std::move(frame_times);
    a.frames = int(a.frame_times.size());
    return {};
}

}  // namespace tracevol
