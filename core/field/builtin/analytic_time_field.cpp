#include "core/field/builtin/analytic_time_field.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <vector>

#include "core/field/builtin/fields.h"
#include "core/util/error.h"

namespace tracevol {

namespace {

// Points per axis (and times) of the lattice behind max_speed(); its corners are the box's and
// the time range's, where a field linear in x and t is fastest.
constexpr int kSpeedLattice = 17;

const std::vector<const builtin::TimeFieldInfo*>& time_registry() {
    static const std::vector<const builtin::TimeFieldInfo*> fields = {
        &builtin::rotating_uniform_time_info(), &builtin::translating_vortex_time_info()};
    return fields;
}

const builtin::TimeFieldInfo* find_time_field(std::string_view name) {
    for (const builtin::TimeFieldInfo* f : time_registry())
        if (name == f->info->name) return f;
    return nullptr;
}

// The snapshot of a time-varying field at one time, as a builtin field.
class TimeSnapshot final : public AnalyticField {
public:
    TimeSnapshot(std::unique_ptr<AnalyticTimeField> field, double t)
        : AnalyticField(field->world_box(), builtin::kDefaultResolution),
          field_(std::move(field)),
          t_(t) {
        init_max_speed();
    }
    std::string_view name() const override { return field_->name(); }
    Vec3 evaluate(const Vec3& p) const override { return field_->evaluate(p, t_); }

private:
    std::unique_ptr<AnalyticTimeField> field_;
    double t_;
};

std::string number_text(double v) {
    char buf[32];
    std::snprintf(buf, sizeof buf, "%.6g", v);
    return buf;
}

}  // namespace

// --- AnalyticTimeField -----------------------------------------------------------------------

AnalyticTimeField::AnalyticTimeField(Box box, TimeRange range)
    : box_(box),
      range_(range),
      dims_{builtin::kDefaultResolution, builtin::kDefaultResolution, builtin::kDefaultResolution} {
}

TimeSampleStatus AnalyticTimeField::sample(const Vec3& p, double t, Vec3* v) const {
    if (!range_.contains(t)) return TimeSampleStatus::OutOfTime;
    if (!bounds().contains(p)) return TimeSampleStatus::OutOfDomain;
    const Vec3 value = evaluate(p + origin_, t);
    if (!is_finite(value)) return TimeSampleStatus::Invalid;
    *v = value;
    return TimeSampleStatus::Ok;
}

Box AnalyticTimeField::bounds() const { return {box_.lo - origin_, box_.hi - origin_}; }

Vec3 AnalyticTimeField::cell_size() const {
    const Vec3 s = box_.size();
    return {s.x / (dims_.x - 1), s.y / (dims_.y - 1), s.z / (dims_.z - 1)};
}

void AnalyticTimeField::set_resolution(Dims dims) {
    if (dims.x >= 2 && dims.y >= 2 && dims.z >= 2) dims_ = dims;
}

Vec3 AnalyticTimeField::move_to_local_frame() {
    origin_ = box_.lo;
    return origin_;
}

void AnalyticTimeField::init_max_speed() {
    const int n = kSpeedLattice;
    const Vec3 size = box_.size();
    double m = 0;
    for (int q = 0; q < n; ++q) {
        const double t = range_.begin + (range_.end - range_.begin) * (double(q) / (n - 1));
        for (int k = 0; k < n; ++k)
            for (int j = 0; j < n; ++j)
                for (int i = 0; i < n; ++i) {
                    const Vec3 p = box_.lo + Vec3{size.x * (double(i) / (n - 1)),
                                                  size.y * (double(j) / (n - 1)),
                                                  size.z * (double(k) / (n - 1))};
                    const double s = length(evaluate(p, t));
                    if (std::isfinite(s)) m = std::max(m, s);
                }
    }
    max_speed_ = m;
}

// --- the builtin side -------------------------------------------------------------------------

std::vector<builtin::ParamInfo> builtin::time_params(double t_end) {
    return {{"t", 0, "time of the snapshot streamlines, info and the volumes see"},
            {"t_begin", 0, "start of the time range pathlines see"},
            {"t_end", t_end, "end of the time range pathlines see"}};
}

std::unique_ptr<AnalyticField> builtin::snapshot_of(std::unique_ptr<AnalyticTimeField> field,
                                                    double t) {
    return std::make_unique<TimeSnapshot>(std::move(field), t);
}

TimeRange builtin::time_range_of(const Params& params, const char* field) {
    const TimeRange r{params.at("t_begin"), params.at("t_end")};
    if (!(r.begin < r.end)) {
        throw Error(ErrorKind::InvalidArgument, std::string("builtin:") + field,
                    "t_begin (" + number_text(r.begin) + ") must be below t_end (" +
                        number_text(r.end) + ")");
    }
    return r;
}

bool is_time_dependent_builtin(std::string_view name) { return find_time_field(name) != nullptr; }

std::unique_ptr<AnalyticTimeField> make_analytic_time_field(
    const std::string& name, const std::map<std::string, double>& params) {
    const std::string context = "builtin:" + name;
    const builtin::TimeFieldInfo* f = find_time_field(name);
    if (!f) {
        std::string known;
        for (const builtin::TimeFieldInfo* g : time_registry())
            known += (known.empty() ? "" : ", ") + std::string(g->info->name);
        throw Error(ErrorKind::InvalidArgument, context,
                    "not a time-varying builtin field; those are: " + known);
    }
    return f->make(builtin::full_params(*f->info, params, context));
}

std::unique_ptr<AnalyticTimeField> make_analytic_time_field(const BuiltinSpec& spec) {
    auto field = make_analytic_time_field(spec.name, spec.params);
    if (spec.dims.x > 0) field->set_resolution(spec.dims);
    return field;
}

}  // namespace tracevol
