#include "jobs/cli/integration_options.h"

#include <charconv>
#include <cmath>
#include <optional>
#include <string>

#include "core/util/error.h"

namespace tracevol::cli {

std::vector<OptionSpec> integration_option_specs() {
    const IntegrationOptions d;
    return {
        {"integrator", true, false, "NAME  dp54 (default), rk4 (fixed step) or rk4-angle"},
        {"tolerance", true, false,
         "T  absolute error tolerance, cell units (default " + format_number(d.abs_tolerance) +
             ")"},
        {"rel-tolerance", true, false, "T  relative error tolerance (default 0)"},
        {"step", true, false,
         "H  rk4 step / first adaptive step, cells (default " + format_number(d.fixed_step) + ")"},
        {"min-step", true, false,
         "H  smallest adaptive step, cells (default " + format_number(d.min_step) + ")"},
        {"max-step", true, false,
         "H  largest adaptive step, cells (default " + format_number(d.max_step) + ")"},
        {"cell-steps", false, false,
         "dp54 on grids: end steps at cell faces (more accurate, slower)"},
        {"max-angle", true, false,
         "DEG  rk4-angle: halve the step above this turn (default " +
             format_number(d.max_angle_deg) + ")"},
        {"min-angle", true, false,
         "DEG  rk4-angle: double the step below this turn (default " +
             format_number(d.min_angle_deg) + ")"},
        {"direction", true, false, "DIR  forward, backward or both (default)"},
        {"time", false, false, "integrate dx/dt = v instead of arc length"},
        {"max-steps", true, false,
         "N  per direction (default " + std::to_string(d.max_steps) + ")"},
        {"max-length", true, false,
         "L  per direction: world units, \"N%\" of the box diagonal or \"N cells\" (default "
         "10 x diagonal)"},
        {"critical-speed", true, false,
         "F  stop below this fraction of the max speed (default " +
             format_number(d.critical_speed) + ")"},
        {"loop-visits", true, false,
         "N  stop after entering one voxel N+1 times (default " + std::to_string(d.loop_visits) +
             ")"},
        {"no-up", false, false, "skip the up vector (saves a curl per point)"},
    };
}

Integrator parse_integrator(const std::string& text, const std::string& context) {
    if (text == "dp54" || text == "dopri5") return Integrator::DormandPrince54;
    if (text == "rk4") return Integrator::Rk4;
    if (text == "rk4-angle") return Integrator::Rk4AngleAdaptive;
    throw Error(ErrorKind::InvalidArgument, context,
                "'" + text + "' is not one of dp54, rk4, rk4-angle");
}

namespace {

struct RelativeLength {
    double value;
    bool percent;  // else cells
};

// "N%" or "N cells" (or "N cell"), N positive and finite; nullopt for anything else.
std::optional<RelativeLength> relative_length(const std::string& text) {
    double x = 0;
    const char* end = text.data() + text.size();
    const auto parsed = std::from_chars(text.data(), end, x, std::chars_format::general);
    if (parsed.ec != std::errc() || parsed.ptr == text.data() || !std::isfinite(x) || !(x > 0))
        return std::nullopt;
    std::string unit(parsed.ptr, end);
    while (!unit.empty() && unit.front() == ' ') unit.erase(0, 1);
    if (unit == "%") return RelativeLength{x, true};
    if (unit == "cells" || unit == "cell") return RelativeLength{x, false};
    return std::nullopt;
}

}  // namespace

double resolve_max_length(const Args& args, const Box& box, double cell) {
    const std::optional<std::string> text = args.str("max-length");
    if (!text) return 0;
    if (const auto r = relative_length(*text)) {
        return r->percent ? r->value / 100 * length(box.size()) : r->value * cell;
    }
    return args.positive_or("max-length", 1);
}

IntegrationOptions integration_options_from(const Args& args) {
    IntegrationOptions o;
    if (auto i = args.str("integrator")) o.integrator = parse_integrator(*i, "--integrator");
    o.abs_tolerance = args.positive_or("tolerance", o.abs_tolerance);
    o.rel_tolerance = args.number_in("rel-tolerance", o.rel_tolerance, 0, 1);
    if (args.has("step")) o.fixed_step = o.initial_step = args.positive_or("step", o.fixed_step);
    o.min_step = args.positive_or("min-step", o.min_step);
    o.max_step = args.positive_or("max-step", o.max_step);
    if (o.min_step > o.max_step) {
        throw Error(ErrorKind::InvalidArgument, "--min-step", "must not exceed --max-step");
    }
    o.cell_steps = args.flag("cell-steps");
    o.max_angle_deg = args.positive_or("max-angle", o.max_angle_deg);
    o.min_angle_deg = args.positive_or("min-angle", o.min_angle_deg);
    if (!(o.min_angle_deg < o.max_angle_deg && o.max_angle_deg < 90)) {
        throw Error(ErrorKind::InvalidArgument, "--max-angle",
                    "need 0 < --min-angle < --max-angle < 90");
    }
    const std::string dir = args.str_or("direction", "both");
    if (dir == "forward")
        o.direction = Direction::Forward;
    else if (dir == "backward")
        o.direction = Direction::Backward;
    else if (dir == "both")
        o.direction = Direction::Both;
    else
        throw Error(ErrorKind::InvalidArgument, "--direction",
                    "'" + dir + "' is not forward, backward or both");
    o.normalize = !args.flag("time");
    o.max_steps = args.int_or("max-steps", o.max_steps, 1, 100000000);
    // World units now; a relative length once the field is known (resolve_max_length).
    o.max_length = 0;
    if (const auto text = args.str("max-length"); text && !relative_length(*text)) {
        try {
            o.max_length = args.positive_or("max-length", 1);
        } catch (const Error&) {
            throw Error(ErrorKind::InvalidArgument, "--max-length",
                        "'" + *text +
                            "' is not a length: a positive number (world units), \"N%\" of the "
                            "box diagonal or \"N cells\"");
        }
    }
    o.critical_speed = args.number_or("critical-speed", o.critical_speed);
    if (!(o.critical_speed >= 0 && o.critical_speed < 1)) {
        throw Error(ErrorKind::InvalidArgument, "--critical-speed", "must be in [0, 1)");
    }
    o.loop_visits = args.int_or("loop-visits", o.loop_visits, 1, 1000000);
    o.compute_up = !args.flag("no-up");
    return o;
}

}  // namespace tracevol::cli
