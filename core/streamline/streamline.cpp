#include "core/streamline/streamline.h"

namespace tracevol {

std::string_view to_string(Integrator i) {
    switch (i) {
        case Integrator::DormandPrince54:
            return "dp54";
        case Integrator::Rk4:
            return "rk4";
        case Integrator::Rk4AngleAdaptive:
            return "rk4-angle";
    }
    return "?";
}

std::string_view to_string(Direction d) {
    switch (d) {
        case Direction::Forward:
            return "forward";
        case Direction::Backward:
            return "backward";
        case Direction::Both:
            return "both";
    }
    return "?";
}

std::string_view to_string(Termination t) {
    switch (t) {
        case Termination::Seed:
            return "seed";
        case Termination::OutOfDomain:
            return "out_of_domain";
        case Termination::CriticalPoint:
            return "critical_point";
        case Termination::Loop:
            return "loop";
        case Termination::MaxSteps:
            return "max_steps";
        case Termination::MaxLength:
            return "max_length";
        case Termination::InvalidValue:
            return "invalid_value";
        case Termination::StepUnderflow:
            return "step_underflow";
        case Termination::OutOfTime:
            return "out_of_time";
        case Termination::MaxTime:
            return "max_time";
    }
    return "?";
}

void translate(std::vector<Streamline>* lines, Vec3 by) {
    for (Streamline& l : *lines) {
        l.seed = l.seed + by;
        for (StreamlinePoint& p : l.points) p.position = p.position + by;
    }
}

void translate(std::vector<Vec3>* points, Vec3 by) {
    for (Vec3& p : *points) p = p + by;
}

}  // namespace tracevol
