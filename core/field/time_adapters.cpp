#include "core/field/time_adapters.h"

namespace tracevol {

TimeSampleStatus SteadyTimeField::sample(const Vec3& p, double t, Vec3* v) const {
    if (!range_.contains(t)) return TimeSampleStatus::OutOfTime;
    switch (field_.sample(p, v)) {
        case SampleStatus::Ok:
            return TimeSampleStatus::Ok;
        case SampleStatus::OutOfDomain:
            return TimeSampleStatus::OutOfDomain;
        case SampleStatus::Invalid:
            break;
    }
    return TimeSampleStatus::Invalid;
}

SampleStatus FieldAtTime::sample(const Vec3& p, Vec3* v) const {
    switch (field_.sample(p, t_, v)) {
        case TimeSampleStatus::Ok:
            return SampleStatus::Ok;
        case TimeSampleStatus::Invalid:
            return SampleStatus::Invalid;
        case TimeSampleStatus::OutOfDomain:
        case TimeSampleStatus::OutOfTime:
        case TimeSampleStatus::NotLoaded:
            break;
    }
    return SampleStatus::OutOfDomain;
}

SampleStatus FieldAtTime::curl(const Vec3& p, Vec3* c) const {
    if (const FieldSampler* steady = field_.as_steady()) return steady->curl(p, c);
    return FieldSampler::curl(p, c);
}

double FieldAtTime::distance_to_cell_face(const Vec3& p, const Vec3& d) const {
    if (const FieldSampler* steady = field_.as_steady()) return steady->distance_to_cell_face(p, d);
    return FieldSampler::distance_to_cell_face(p, d);
}

}  // namespace tracevol
