// Private to core/field/builtin: the table entry each builtin field's file provides (name,
// summary, parameters with defaults, factory); analytic_field.cpp gathers them into the
// registry behind make_analytic_field(). Depends on analytic_field.h.
#pragma once

#include <map>
#include <memory>
#include <string>
#include <vector>

#include "core/field/builtin/analytic_field.h"
#include "core/field/builtin/analytic_time_field.h"

namespace tracevol::builtin {

// Every parameter of the field, defaults filled in and checked.
using Params = std::map<std::string, double>;

struct ParamInfo {
    const char* name;
    double default_value;
    const char* help;
    bool positive = false;  // the value must be > 0
};

struct FieldInfo {
    const char* name;
    const char* summary;  // what it is and its domain
    std::vector<ParamInfo> params;
    std::unique_ptr<AnalyticField> (*make)(const Params& params);
};

// The grid resolution a field gets when the name gives none.
inline constexpr int kDefaultResolution = 64;

const FieldInfo& abc_field_info();
const FieldInfo& burgers_field_info();
const FieldInfo& hill_field_info();
const FieldInfo& lorenz_field_info();
const FieldInfo& shear_field_info();
const FieldInfo& sink_field_info();
const FieldInfo& source_field_info();
const FieldInfo& spiral_field_info();
const FieldInfo& tornado_field_info();
const FieldInfo& uniform_field_info();
const FieldInfo& zero_field_info();
// Time-varying fields: their entry makes the snapshot at parameter t.
const FieldInfo& rotating_uniform_field_info();
const FieldInfo& translating_vortex_field_info();

// A time-varying field's own factory, beside its FieldInfo (the same parameters).
struct TimeFieldInfo {
    const FieldInfo* info;
    std::unique_ptr<AnalyticTimeField> (*make)(const Params& params);
};
const TimeFieldInfo& rotating_uniform_time_info();
const TimeFieldInfo& translating_vortex_time_info();

// The parameters a time-varying field takes besides its own: t (the snapshot's time) and the
// time range [t_begin, t_end].
std::vector<ParamInfo> time_params(double t_end);
// The snapshot of `field` at time t as a builtin field (exact, with its own max speed).
std::unique_ptr<AnalyticField> snapshot_of(std::unique_ptr<AnalyticTimeField> field, double t);
// The time range [t_begin, t_end] of the parameters; throws Error(InvalidArgument) for an
// empty one.
TimeRange time_range_of(const Params& params, const char* field);

// Every parameter with its default filled in, after checking the given ones (unknown names
// and bad values are errors that list the known ones).
Params full_params(const FieldInfo& info, const std::map<std::string, double>& params,
                   const std::string& context);

// Curl result helper for fields with an exact curl: the same domain and validity rules as
// sample(), so callers see one behaviour whichever curl a field uses.
inline SampleStatus exact_curl(const AnalyticField& f, const Vec3& p, const Vec3& value, Vec3* c) {
    if (!f.bounds().contains(p)) return SampleStatus::OutOfDomain;
    if (!is_finite(value)) return SampleStatus::Invalid;
    *c = value;
    return SampleStatus::Ok;
}

}  // namespace tracevol::builtin
