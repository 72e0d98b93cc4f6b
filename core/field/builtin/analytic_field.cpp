#include "core/field/builtin/analytic_field.h"

#include <algorithm>
#include <charconv>
#include <cmath>
#include <cstdio>
#include <string>
#include <system_error>

#include "core/field/builtin/fields.h"
#include "core/io/file_bytes.h"
#include "core/util/error.h"
#include "core/util/parallel.h"

namespace tracevol {

namespace {

using builtin::FieldInfo;
using builtin::ParamInfo;

constexpr std::string_view kPrefix = "builtin:";
constexpr int kMinResolution = 2, kMaxResolution = 2048;
// Points per axis of the lattice behind max_speed(): odd, so a centred singularity is hit
// exactly (and skipped as non-finite) rather than approached.
constexpr int kSpeedLattice = 65;

// Sorted by name: builtin_field_names() and the error lists come out in this order.
const std::vector<const FieldInfo*>& registry() {
    static const std::vector<const FieldInfo*> fields = [] {
        std::vector<const FieldInfo*> f = {
            &builtin::abc_field_info(),
            &builtin::burgers_field_info(),
            &builtin::hill_field_info(),
            &builtin::lorenz_field_info(),
            &builtin::shear_field_info(),
            &builtin::sink_field_info(),
            &builtin::source_field_info(),
            &builtin::spiral_field_info(),
            &builtin::tornado_field_info(),
            &builtin::uniform_field_info(),
            &builtin::zero_field_info(),
            &builtin::rotating_uniform_field_info(),
            &builtin::translating_vortex_field_info(),
        };
        std::sort(f.begin(), f.end(), [](const FieldInfo* a, const FieldInfo* b) {
            return std::string_view(a->name) < std::string_view(b->name);
        });
        return f;
    }();
    return fields;
}

std::string join_names() {
    std::string s;
    for (const FieldInfo* f : registry()) {
        if (!s.empty()) s += ", ";
        s += f->name;
    }
    return s;
}

const FieldInfo& find_field(std::string_view name, const std::string& context) {
    for (const FieldInfo* f : registry()) {
        if (name == f->name) return *f;
    }
    throw Error(ErrorKind::InvalidArgument, context,
                "unknown builtin field '" + std::string(name) + "'; known: " + join_names());
}

const ParamInfo* find_param(const FieldInfo& f, std::string_view key) {
    for (const ParamInfo& p : f.params) {
        if (key == p.name) return &p;
    }
    return nullptr;
}

[[noreturn]] void unknown_param(const FieldInfo& f, std::string_view key,
                                const std::string& context) {
    std::string known;
    for (const ParamInfo& p : f.params) {
        if (!known.empty()) known += ", ";
        known += p.name;
    }
    throw Error(ErrorKind::InvalidArgument, context,
                "unknown parameter '" + std::string(key) + "' for builtin field " + f.name +
                    (known.empty() ? " (it takes none)" : "; its parameters: " + known));
}

std::string format_number(double v) {
    char buf[32];
    std::snprintf(buf, sizeof buf, "%.6g", v);
    return buf;
}

void check_value(const FieldInfo& f, const ParamInfo& p, double value, const std::string& context) {
    if (!std::isfinite(value)) {
        throw Error(ErrorKind::InvalidArgument, context,
                    std::string("parameter ") + p.name + " of " + f.name + " must be finite");
    }
    if (p.positive && !(value > 0)) {
        throw Error(ErrorKind::InvalidArgument, context,
                    std::string("parameter ") + p.name + " of " + f.name + " must be > 0, got " +
                        format_number(value));
    }
}

double parse_number(std::string_view key, std::string_view text, const std::string& context) {
    double value = 0;
    const char* end = text.data() + text.size();
    const auto [ptr, ec] = std::from_chars(text.data(), end, value);
    if (text.empty() || ec != std::errc() || ptr != end || !std::isfinite(value)) {
        throw Error(ErrorKind::InvalidArgument, context,
                    "bad number '" + std::string(text) + "' for parameter " + std::string(key));
    }
    return value;
}

int parse_axis(std::string_view part, std::string_view token, const std::string& context) {
    int n = 0;
    const char* end = part.data() + part.size();
    const auto [ptr, ec] = std::from_chars(part.data(), end, n);
    if (part.empty() || ptr != end || (ec != std::errc() && ec != std::errc::result_out_of_range)) {
        throw Error(ErrorKind::InvalidArgument, context,
                    "bad resolution '" + std::string(token) + "': expected N or NXxNYxNZ");
    }
    if (ec == std::errc::result_out_of_range || n < kMinResolution || n > kMaxResolution) {
        throw Error(ErrorKind::InvalidArgument, context,
                    "resolution " + std::string(part) + " is out of range [" +
                        std::to_string(kMinResolution) + ", " + std::to_string(kMaxResolution) +
                        "]");
    }
    return n;
}

Dims parse_resolution(std::string_view token, const std::string& context) {
    std::vector<std::string_view> parts;
    std::size_t start = 0;
    while (true) {
        const std::size_t x = token.find('x', start);
        parts.push_back(token.substr(start, x == std::string_view::npos ? x : x - start));
        if (x == std::string_view::npos) break;
        start = x + 1;
    }
    if (parts.size() != 1 && parts.size() != 3) {
        throw Error(ErrorKind::InvalidArgument, context,
                    "bad resolution '" + std::string(token) + "': expected N or NXxNYxNZ");
    }
    int n[3];
    for (std::size_t a = 0; a < parts.size(); ++a) n[a] = parse_axis(parts[a], token, context);
    return parts.size() == 1 ? Dims{n[0], n[0], n[0]} : Dims{n[0], n[1], n[2]};
}

}  // namespace

// --- AnalyticField ---------------------------------------------------------------------------

AnalyticField::AnalyticField(Box box, int default_resolution)
    : box_(box), default_resolution_(std::max(default_resolution, kMinResolution)) {}

Vec3 AnalyticField::flow_map(const Vec3&, double) const {
    throw Error(ErrorKind::Unsupported, std::string(kPrefix) + std::string(name()),
                "this field has no closed-form flow map");
}

SampleStatus AnalyticField::sample(const Vec3& p, Vec3* v) const {
    if (!box_.contains(p)) return SampleStatus::OutOfDomain;
    const Vec3 value = evaluate(p);
    if (!is_finite(value)) return SampleStatus::Invalid;
    *v = value;
    return SampleStatus::Ok;
}

Vec3 AnalyticField::cell_size() const { return box_.size() / double(default_resolution_ - 1); }

Vec3 AnalyticField::curl_step() const { return box_.size() * 1e-5; }

double AnalyticField::max_speed() const {
    if (speed_lattice_) std::call_once(speed_once_, [this] { max_speed_ = lattice_max_speed(); });
    return max_speed_;
}

double AnalyticField::lattice_max_speed() const {
    const int n = kSpeedLattice;
    const Vec3 lo = box_.lo, size = box_.size();
    // One slot per z slice, so the result is the same for any thread count.
    std::vector<double> slice_max(n, 0.0);
    parallel_for(n, 0, [&](std::size_t begin, std::size_t end) {
        for (std::size_t k = begin; k < end; ++k) {
            double m = 0;
            for (int j = 0; j < n; ++j) {
                for (int i = 0; i < n; ++i) {
                    const Vec3 p{lo.x + size.x * (double(i) / (n - 1)),
                                 lo.y + size.y * (double(j) / (n - 1)),
                                 lo.z + size.z * (double(k) / (n - 1))};
                    const double s = length(evaluate(p));
                    if (std::isfinite(s)) m = std::max(m, s);
                }
            }
            slice_max[k] = m;
        }
    });
    return *std::max_element(slice_max.begin(), slice_max.end());
}

VectorField AnalyticField::sample_grid(Dims dims, int threads) const {
    const std::string context = std::string(kPrefix) + std::string(name());
    if (dims.x < 2 || dims.y < 2 || dims.z < 2) {
        throw Error(ErrorKind::InvalidArgument, context,
                    "a sampled grid needs at least 2 points per axis, got " +
                        std::to_string(dims.x) + " x " + std::to_string(dims.y) + " x " +
                        std::to_string(dims.z));
    }
    checked_product(
        context, kDefaultMemoryLimit,
        {std::uint64_t(dims.x), std::uint64_t(dims.y), std::uint64_t(dims.z), 3 * sizeof(float)});
    const Vec3 lo = box_.lo, size = box_.size();
    std::vector<float> data(3 * dims.count());
    const std::size_t slice = std::size_t(dims.x) * dims.y;
    parallel_for(dims.z, threads, [&](std::size_t begin, std::size_t end) {
        for (std::size_t k = begin; k < end; ++k) {
            // Point (i,j,k) sits at lo + size * i/(n-1) (the tornado's x = i/(nx-1)), so the
            // far face is hit exactly rather than by accumulating a spacing.
            const double z = lo.z + size.z * (double(k) / (dims.z - 1));
            float* out = &data[3 * k * slice];
            for (int j = 0; j < dims.y; ++j) {
                const double y = lo.y + size.y * (double(j) / (dims.y - 1));
                for (int i = 0; i < dims.x; ++i) {
                    const double x = lo.x + size.x * (double(i) / (dims.x - 1));
                    const Vec3 v = evaluate({x, y, z});
                    *out++ = float(v.x);
                    *out++ = float(v.y);
                    *out++ = float(v.z);
                }
            }
        }
    });
    const Vec3 spacing{size.x / (dims.x - 1), size.y / (dims.y - 1), size.z / (dims.z - 1)};
    return VectorField(dims, lo, spacing, std::move(data));
}

// --- names, parsing and the factory ----------------------------------------------------------

bool is_builtin_name(std::string_view text) { return text.starts_with(kPrefix); }

BuiltinSpec parse_builtin_spec(std::string_view text) {
    const std::string context(text);
    if (!is_builtin_name(text)) {
        throw Error(ErrorKind::InvalidArgument, context,
                    "expected builtin:NAME[:N | :NXxNYxNZ][:key=value...]");
    }
    std::vector<std::string_view> tokens;
    std::string_view rest = text.substr(kPrefix.size());
    while (true) {
        const std::size_t colon = rest.find(':');
        tokens.push_back(rest.substr(0, colon));
        if (colon == std::string_view::npos) break;
        rest = rest.substr(colon + 1);
    }
    if (tokens[0].empty()) {
        throw Error(ErrorKind::InvalidArgument, context,
                    "missing builtin field name; known: " + join_names());
    }
    const FieldInfo& info = find_field(tokens[0], context);
    BuiltinSpec spec;
    spec.name = info.name;
    std::size_t t = 1;
    if (t < tokens.size() && tokens[t].find('=') == std::string_view::npos) {
        spec.dims = parse_resolution(tokens[t], context);
        ++t;
    }
    for (; t < tokens.size(); ++t) {
        const std::string_view token = tokens[t];
        const std::size_t eq = token.find('=');
        if (eq == std::string_view::npos || eq == 0) {
            throw Error(ErrorKind::InvalidArgument, context,
                        "expected key=value, got '" + std::string(token) + "'");
        }
        const std::string_view key = token.substr(0, eq);
        const ParamInfo* p = find_param(info, key);
        if (p == nullptr) unknown_param(info, key, context);
        const double value = parse_number(key, token.substr(eq + 1), context);
        check_value(info, *p, value, context);
        if (!spec.params.emplace(std::string(key), value).second) {
            throw Error(ErrorKind::InvalidArgument, context,
                        "parameter " + std::string(key) + " given twice");
        }
    }
    return spec;
}

std::vector<std::string> builtin_fields_with_param(std::string_view param) {
    std::vector<std::string> names;
    for (const FieldInfo* f : registry())
        if (find_param(*f, param) != nullptr) names.emplace_back(f->name);
    return names;
}

std::vector<std::string> builtin_field_names() {
    std::vector<std::string> names;
    for (const FieldInfo* f : registry()) names.emplace_back(f->name);
    return names;
}

std::string builtin_field_help() {
    std::string s = "builtin:NAME[:N | :NXxNYxNZ][:key=value...]  (N in [" +
                    std::to_string(kMinResolution) + ", " + std::to_string(kMaxResolution) +
                    "], default " + std::to_string(builtin::kDefaultResolution) + ")\n";
    for (const FieldInfo* f : registry()) {
        s += "  " + std::string(f->name) + ": " + f->summary + "\n";
        for (const ParamInfo& p : f->params) {
            s += "      " + std::string(p.name) + "=" + format_number(p.default_value) + "  " +
                 p.help + "\n";
        }
    }
    return s;
}

builtin::Params builtin::full_params(const FieldInfo& info,
                                     const std::map<std::string, double>& params,
                                     const std::string& context) {
    Params full;
    for (const auto& [key, value] : params) {
        const ParamInfo* p = find_param(info, key);
        if (p == nullptr) unknown_param(info, key, context);
        check_value(info, *p, value, context);
    }
    for (const ParamInfo& p : info.params) {
        const auto it = params.find(p.name);
        full[p.name] = it == params.end() ? p.default_value : it->second;
    }
    return full;
}

std::unique_ptr<AnalyticField> make_analytic_field(const std::string& name,
                                                   const std::map<std::string, double>& params) {
    const std::string context = std::string(kPrefix) + name;
    const FieldInfo& info = find_field(name, context);
    return info.make(builtin::full_params(info, params, context));
}

VectorField make_builtin_grid(std::string_view text, int threads) {
    const BuiltinSpec spec = parse_builtin_spec(text);
    const std::unique_ptr<AnalyticField> field = make_analytic_field(spec.name, spec.params);
    const int n = field->default_resolution();
    const Dims dims = spec.dims == Dims{} ? Dims{n, n, n} : spec.dims;
    return field->sample_grid(dims, threads);
}

}  // namespace tracevol
