#include "jobs/spec/spec_json.h"

#include <algorithm>
#include <charconv>
#include <cmath>
#include <filesystem>
#include <limits>
#include <optional>
#include <set>
#include <string_view>
#include <tuple>
#include <utility>

#include "core/field/builtin/analytic_field.h"
#include "core/field/builtin/analytic_time_field.h"
#include "core/io/file_bytes.h"
#include "core/util/error.h"
#include "core/util/utf8.h"

namespace tracevol {

namespace {

namespace fs = std::filesystem;
using Json = nlohmann::ordered_json;

constexpr double kInf = std::numeric_limits<double>::infinity();
constexpr std::uint64_t kMaxSpecBytes = std::uint64_t(16) << 20;

// ---- Formatting ---------------------------------------------------------------------------

// The shortest text that reads back as v; integers without an exponent.
std::string num(double v) {
    if (std::isinf(v)) return v > 0 ? "inf" : "-inf";
    if (v == std::floor(v) && std::fabs(v) < 1e15) return std::to_string(static_cast<long long>(v));
    char buf[32];
    const auto r = std::to_chars(buf, buf + sizeof buf, v, std::chars_format::general);
    return std::string(buf, r.ptr);
}

std::string hex_byte(unsigned char c) {
    constexpr char kHex[] = "0123456789abcdef";
    return {'\\', 'x', kHex[c >> 4], kHex[c & 15]};
}

// Text as a message may show it on a terminal or in a JSON body: well-formed UTF-8 as it is,
// control characters and bytes that are not UTF-8 as \xNN (\n, \t, \r for those), never raw.
// With `quoted`, '"' and '\\' are escaped too, so the text reads back unambiguously.
std::string printable(std::string_view s, bool quoted = false) {
    std::string out;
    out.reserve(s.size());
    for (std::size_t i = 0; i < s.size();) {
        const auto c = static_cast<unsigned char>(s[i]);
        const std::size_t n = utf8_sequence(s, i);
        if (n > 1) {
            out.append(s, i, n);
            i += n;
            continue;
        }
        ++i;
        if (c == '\n') {
            out += "\\n";
        } else if (c == '\t') {
            out += "\\t";
        } else if (c == '\r') {
            out += "\\r";
        } else if (c < 0x20 || c >= 0x7f) {
            out += hex_byte(c);
        } else {
            if (quoted && (c == '"' || c == '\\')) out += '\\';
            out += static_cast<char>(c);
        }
    }
    return out;
}

std::string in_quotes(std::string_view s) {
    std::string out;  // appended, not "\"" + s: GCC 12 warns falsely (-Wrestrict) on that
    out.reserve(s.size() + 2);
    out += '"';
    out += printable(s, true);
    out += '"';
    return out;
}

// A value as an error message shows it: scalars as JSON (strings through in_quotes, so even a
// document built in code with bytes that are not UTF-8 prints), containers by kind and size.
std::string describe(const Json& v) {
    if (v.is_object()) return "an object";
    if (v.is_array()) {
        if (v.empty()) return "an empty array";
        const std::size_t n = v.size();
        const std::string count = std::to_string(n);
        if (std::all_of(v.begin(), v.end(), [](const Json& e) { return e.is_number(); }))
            return "an array of " + count + (n == 1 ? " number" : " numbers");
        return "an array of " + count + (n == 1 ? " element" : " elements");
    }
    if (v.is_string()) {
        const std::string& s = v.get_ref<const std::string&>();
        if (s.size() <= 60) return in_quotes(s);
        std::string out = in_quotes(prefix_of(s, 50));
        out.insert(out.size() - 1, "...");
        return out;
    }
    return v.dump();  // a number, true, false or null
}

std::string vec_text(const Vec3& v) {
    std::string out = "[";  // appended: see in_quotes
    out += num(v.x);
    out += ", ";
    out += num(v.y);
    out += ", ";
    out += num(v.z);
    out += ']';
    return out;
}

std::string escape_token(std::string_view key) {
    std::string out;
    for (char ch : key) {
        if (ch == '~')
            out += "~0";
        else if (ch == '/')
            out += "~1";
        else
            out += ch;
    }
    return out;
}

std::string child(const std::string& ptr, std::string_view key) {
    return ptr + "/" + escape_token(key);
}
std::string child(const std::string& ptr, std::size_t index) {
    return ptr + "/" + std::to_string(index);
}

// Levenshtein distance, for "did you mean".
std::size_t edit_distance(std::string_view a, std::string_view b) {
    std::vector<std::size_t> row(b.size() + 1);
    for (std::size_t j = 0; j <= b.size(); ++j) row[j] = j;
    for (std::size_t i = 1; i <= a.size(); ++i) {
        std::size_t diag = row[0];
        row[0] = i;
        for (std::size_t j = 1; j <= b.size(); ++j) {
            const std::size_t up = row[j];
            row[j] = std::min({row[j] + 1, row[j - 1] + 1, diag + (a[i - 1] != b[j - 1])});
            diag = up;
        }
    }
    return row[b.size()];
}

// ---- Ranges -------------------------------------------------------------------------------

struct Range {
    double lo, hi;
    bool lo_open = false, hi_open = false;

    bool contains(double v) const {
        return (lo_open ? v > lo : v >= lo) && (hi_open ? v < hi : v <= hi);
    }
    std::string text() const {
        return std::string(lo_open ? "(" : "[") + num(lo) + ", " + num(hi) + (hi_open ? ")" : "]");
    }
};

Range closed(double lo, double hi) { return {lo, hi, false, false}; }
Range open(double lo, double hi) { return {lo, hi, true, true}; }
Range left_open(double lo, double hi) { return {lo, hi, true, false}; }
const Range kPositive = open(0, kInf);
const Range kNonNegative{0, kInf, false, true};
const Range kAnyFinite = open(-kInf, kInf);

// Ranges shared by the checker and docs/spec.md (keep them in step).
const Range kThetaDeg = open(0, 90);
const Range kStepCells = left_open(0, 100);
const Range kAngleDeg = open(0, 90);
const Range kUnit = closed(0, 1);
const Range kPhong = closed(0, 4);
const Range kShininess = closed(1, 1000);
const Range kStepVoxels = closed(0.05, 8);
const Range kLRepeat = left_open(0, 1000);
const Range kLOffset = closed(-1e6, 1e6);
const Range kCoherenceK = left_open(0, 10);
const Range kFovDeg = open(0, 180);
const Range kLOffsetPerFrame = closed(-100, 100);
const Range kOrbitDeg = closed(-360, 360);
const Range kVideoFps = left_open(0, 240);
constexpr int kMaxVolume = 2048;  // GL 4.5 guarantees 3D textures of 2048 per axis
constexpr int kMaxTexture = 2048;
constexpr int kMaxViews = 64;
constexpr int kMaxClipPlanes = 8;
constexpr std::size_t kMaxSeeds = 1000000;
constexpr std::uint64_t kMinMemory = std::uint64_t(1) << 20;
constexpr std::uint64_t kMaxMemory = std::uint64_t(1) << 40;

// ---- The checker ---------------------------------------------------------------------------

struct Checker {
    std::vector<SpecError> errors;
    void error(std::string ptr, std::string message) {
        errors.push_back({std::move(ptr), std::move(message)});
    }
};

bool read_number(Checker& c, const Json& v, const std::string& ptr, const Range& r, double* out) {
    if (!v.is_number()) {
        c.error(ptr, "expected a number, got " + describe(v));
        return false;
    }
    const double x = v.get<double>();
    if (!std::isfinite(x)) {
        c.error(ptr, "expected a finite number, got " + describe(v));
        return false;
    }
    if (!r.contains(x)) {
        c.error(ptr, num(x) + " is not in " + r.text());
        return false;
    }
    *out = x;
    return true;
}

// An integer (10 or 10.0) in [lo, hi].
bool read_integer(Checker& c, const Json& v, const std::string& ptr, std::int64_t lo,
                  std::int64_t hi, std::int64_t* out) {
    const bool integral =
        v.is_number_integer() || (v.is_number_float() && std::isfinite(v.get<double>()) &&
                                  v.get<double>() == std::floor(v.get<double>()));
    if (!integral) {
        c.error(ptr, "expected an integer, got " + describe(v));
        return false;
    }
    const std::string range = "[" + std::to_string(lo) + ", " + std::to_string(hi) + "]";
    if (v.is_number_unsigned() && v.get<std::uint64_t>() > std::uint64_t(hi)) {
        c.error(ptr, v.dump() + " is not in " + range);
        return false;
    }
    const double d = v.get<double>();
    if (!(d >= double(lo) && d <= double(hi))) {
        c.error(ptr, describe(v) + " is not in " + range);
        return false;
    }
    *out = v.is_number_float() ? static_cast<std::int64_t>(d) : v.get<std::int64_t>();
    return true;
}

bool read_int(Checker& c, const Json& v, const std::string& ptr, int lo, int hi, int* out) {
    std::int64_t x = 0;
    if (!read_integer(c, v, ptr, lo, hi, &x)) return false;
    *out = static_cast<int>(x);
    return true;
}

bool read_bool(Checker& c, const Json& v, const std::string& ptr, bool* out) {
    if (!v.is_boolean()) {
        c.error(ptr, "expected true or false, got " + describe(v));
        return false;
    }
    *out = v.get<bool>();
    return true;
}

bool read_string(Checker& c, const Json& v, const std::string& ptr, bool nonempty,
                 std::string* out) {
    if (!v.is_string()) {
        c.error(ptr, "expected a string, got " + describe(v));
        return false;
    }
    if (nonempty && v.get_ref<const std::string&>().empty()) {
        c.error(ptr, "must not be empty");
        return false;
    }
    *out = v.get<std::string>();
    return true;
}

bool read_vec3(Checker& c, const Json& v, const std::string& ptr, bool nonzero, Vec3* out) {
    if (!v.is_array() || v.size() != 3) {
        c.error(ptr, "expected [x, y, z], got " + describe(v));
        return false;
    }
    Vec3 p;
    bool ok = true;
    for (int i = 0; i < 3; ++i) ok &= read_number(c, v[i], child(ptr, i), kAnyFinite, &p[i]);
    if (!ok) return false;
    if (nonzero && p == Vec3{}) {
        c.error(ptr, "must not be [0, 0, 0]");
        return false;
    }
    *out = p;
    return true;
}

template <class E>
using Names = std::vector<std::pair<std::string_view, E>>;

template <class E>
bool read_choice(Checker& c, const Json& v, const std::string& ptr, const Names<E>& names, E* out) {
    std::string list;
    for (std::size_t i = 0; i < names.size(); ++i) {
        if (i > 0 && names[i].second == names[i - 1].second) continue;  // aliases
        list += (list.empty() ? "" : ", ") + in_quotes(names[i].first);
    }
    if (v.is_string()) {
        for (const auto& [name, value] : names) {
            if (v.get_ref<const std::string&>() == name) {
                *out = value;
                return true;
            }
        }
    }
    c.error(ptr, "expected one of " + list + ", got " + describe(v));
    return false;
}

// Bytes: an integer (10 or 10.0), or a string with a K/M/G/T suffix (binary units). NaN and
// infinities ("nan", "inf") are not byte counts; the range check is written so that NaN fails.
bool read_bytes(Checker& c, const Json& v, const std::string& ptr, std::uint64_t* out) {
    double bytes = -1;
    if (v.is_number_integer() ||
        (v.is_number_float() && v.get<double>() == std::floor(v.get<double>()))) {
        bytes = v.get<double>();
    } else if (v.is_string()) {
        std::string s = v.get<std::string>();
        double scale = 1;
        if (!s.empty()) {
            const char u = static_cast<char>(std::toupper(static_cast<unsigned char>(s.back())));
            const std::string_view units = "KMGT";
            if (const auto k = units.find(u); k != std::string_view::npos) {
                scale = std::ldexp(1.0, 10 * int(k + 1));
                s.pop_back();
            }
        }
        double x = 0;
        const auto r = std::from_chars(s.data(), s.data() + s.size(), x);
        if (!s.empty() && r.ec == std::errc() && r.ptr == s.data() + s.size() && std::isfinite(x))
            bytes = x * scale;
    }
    if (!(bytes >= 0)) {
        c.error(ptr,
                "expected a byte count (an integer, or a string like \"512M\" or \"8G\"), got " +
                    describe(v));
        return false;
    }
    if (!(bytes >= double(kMinMemory) && bytes <= double(kMaxMemory))) {
        c.error(ptr, describe(v) + " is not in [1M, 1T] (" + std::to_string(kMinMemory) + " to " +
                         std::to_string(kMaxMemory) + " bytes)");
        return false;
    }
    *out = static_cast<std::uint64_t>(bytes);
    return true;
}

// N (the same on every axis) or [NX, NY, NZ], each in [lo, hi]; 0 too when allow_zero.
bool read_dims(Checker& c, const Json& v, const std::string& ptr, int lo, int hi, bool allow_zero,
               Dims* out) {
    const std::string range =
        (allow_zero ? "0 or in [" : "[") + std::to_string(lo) + ", " + std::to_string(hi) + "]";
    auto one = [&](const Json& e, const std::string& p, int* n) {
        std::int64_t x = 0;
        if (!read_integer(c, e, p, std::numeric_limits<int>::min(), std::numeric_limits<int>::max(),
                          &x)) {
            return false;
        }
        if (!((x >= lo && x <= hi) || (allow_zero && x == 0))) {
            c.error(p, std::to_string(x) + " is not " + (allow_zero ? "" : "in ") + range);
            return false;
        }
        *n = static_cast<int>(x);
        return true;
    };
    if (v.is_number()) {
        int n = 0;
        if (!one(v, ptr, &n)) return false;
        *out = {n, n, n};
        return true;
    }
    if (v.is_array() && v.size() == 3) {
        Dims d;
        bool ok = one(v[0], child(ptr, 0), &d.x);
        ok &= one(v[1], child(ptr, 1), &d.y);
        ok &= one(v[2], child(ptr, 2), &d.z);
        if (!ok) return false;
        if (allow_zero && (d.x == 0 || d.y == 0 || d.z == 0) && !(d == Dims{0, 0, 0})) {
            c.error(ptr, "0 means the field's grid: give it as 0, not per axis");
            return false;
        }
        *out = d;
        return true;
    }
    c.error(ptr, "expected an integer N or [NX, NY, NZ], got " + describe(v));
    return false;
}

// Which relative units a length key takes besides world units and "N%": "voxels" for keys
// about a volume (trace or coherence), "cells" for keys about the field's grid.
enum class RelativeTo { Volume, Grid };

const char* unit_name(LengthUnit u) {
    switch (u) {
        case LengthUnit::Percent:
            return "%";
        case LengthUnit::Voxels:
            return " voxels";
        case LengthUnit::Cells:
            return " cells";
        case LengthUnit::World:
            break;
    }
    return "";
}

// A length: a number (world units), or a string "N%" (of the box diagonal), "N voxels" (for
// keys about a volume) or "N cells" (of the field's grid); N in `r` either way.
bool read_length(Checker& c, const Json& v, const std::string& ptr, const Range& r, RelativeTo rel,
                 Length* out) {
    const std::string units =
        rel == RelativeTo::Volume ? "\"N%\" or \"N voxels\"" : "\"N%\" or \"N cells\"";
    if (v.is_number()) {
        double x = 0;
        if (!read_number(c, v, ptr, r, &x)) return false;
        *out = {x, LengthUnit::World};
        return true;
    }
    if (!v.is_string()) {
        c.error(ptr, "expected a length: a number (world units) or a string " + units + ", got " +
                         describe(v));
        return false;
    }
    const std::string& text = v.get_ref<const std::string&>();
    double x = 0;
    const char* begin = text.data();
    const char* end = text.data() + text.size();
    const auto parsed = std::from_chars(begin, end, x, std::chars_format::general);
    std::string unit(parsed.ptr, end);
    while (!unit.empty() && unit.front() == ' ') unit.erase(0, 1);
    LengthUnit u = LengthUnit::World;
    if (unit == "%")
        u = LengthUnit::Percent;
    else if (rel == RelativeTo::Volume && (unit == "voxels" || unit == "voxel"))
        u = LengthUnit::Voxels;
    else if (rel == RelativeTo::Grid && (unit == "cells" || unit == "cell"))
        u = LengthUnit::Cells;
    if (parsed.ec != std::errc() || parsed.ptr == begin || u == LengthUnit::World ||
        !std::isfinite(x)) {
        c.error(ptr, "expected a length: a number (world units) or a string " + units + ", got " +
                         describe(v));
        return false;
    }
    if (!r.contains(x)) {
        c.error(ptr, num(x) + " is not in " + r.text() + " (" + in_quotes(text) + ")");
        return false;
    }
    *out = {x, u};
    return true;
}

// The JSON of a length: a number in world units, else its string.
Json length_json(const Length& l) {
    if (l.unit == LengthUnit::World) return l.value;
    return num(l.value) + unit_name(l.unit);
}

// One JSON object being read: remembers which keys were read (or deliberately refused), so
// that finish() can report the rest as unknown, with a suggestion.
class Obj {
public:
    Obj(Checker& c, const Json& j, std::string ptr) : c_(c), j_(j), ptr_(std::move(ptr)) {}

    Checker& checker() { return c_; }
    std::string at(std::string_view key) const { return child(ptr_, key); }
    const std::string& ptr() const { return ptr_; }
    bool has(std::string_view key) {
        known_.insert(std::string(key));
        return j_.contains(std::string(key));
    }

    const Json* get(std::string_view key) {
        known_.insert(std::string(key));
        const auto it = j_.find(std::string(key));
        if (it == j_.end()) return nullptr;
        used_.insert(std::string(key));
        return &*it;
    }
    // A known key that must not be here: an error saying why, if present.
    void forbid(std::string_view key, const std::string& why) {
        if (get(key)) c_.error(at(key), why);
    }

    bool number(std::string_view key, const Range& r, double* out) {
        const Json* v = get(key);
        return v && read_number(c_, *v, at(key), r, out);
    }
    bool integer(std::string_view key, int lo, int hi, int* out) {
        const Json* v = get(key);
        return v && read_int(c_, *v, at(key), lo, hi, out);
    }
    bool boolean(std::string_view key, bool* out) {
        const Json* v = get(key);
        return v && read_bool(c_, *v, at(key), out);
    }
    bool string(std::string_view key, bool nonempty, std::string* out) {
        const Json* v = get(key);
        return v && read_string(c_, *v, at(key), nonempty, out);
    }
    bool vec3(std::string_view key, bool nonzero, Vec3* out) {
        const Json* v = get(key);
        return v && read_vec3(c_, *v, at(key), nonzero, out);
    }
    template <class E>
    bool choice(std::string_view key, const Names<E>& names, E* out) {
        const Json* v = get(key);
        return v && read_choice(c_, *v, at(key), names, out);
    }

    void finish() {
        for (auto it = j_.begin(); it != j_.end(); ++it) {
            if (used_.count(it.key())) continue;
            std::string best;
            std::size_t best_d = 3;
            for (const auto& k : known_) {
                const std::size_t d = edit_distance(it.key(), k);
                if (d < best_d) best_d = d, best = k;
            }
            std::string message = "unknown key";
            if (!best.empty()) {
                message += "; did you mean " + in_quotes(best) + "?";
            } else {
                message += " (known here:";
                for (const auto& k : known_) message += " " + k;
                message += ")";
            }
            c_.error(at(it.key()), message);
        }
    }

private:
    Checker& c_;
    const Json& j_;
    std::string ptr_;
    std::set<std::string> known_, used_;
};

const Json& empty_object() {
    static const Json e = Json::object();
    return e;
}

// The object at v (an empty one when v is null), or null after reporting a non-object.
const Json* object_or_null(Checker& c, const Json* v, const std::string& ptr) {
    if (!v) return &empty_object();
    if (!v->is_object()) {
        c.error(ptr, "expected an object, got " + describe(*v));
        return nullptr;
    }
    return v;
}

// Keys that exist only under some values of a choice key (lines source, integrator, mode):
// use() says whether `key` applies, and refuses it with the reason when it does not.
class Variant {
public:
    // `value` is shown quoted unless it is a JSON literal (true, false).
    Variant(Obj& obj, std::string key, std::string value, bool quote = true)
        : obj_(obj), key_(std::move(key)), value_(std::move(value)), quote_(quote) {}

    bool use(std::string_view key, std::initializer_list<std::string_view> where) {
        for (auto w : where)
            if (w == value_) return true;
        auto show = [&](std::string_view v) { return quote_ ? in_quotes(v) : std::string(v); };
        std::string list;
        for (auto w : where) list += (list.empty() ? "" : ", ") + show(w);
        obj_.forbid(
            key, "has no effect with " + key_ + " " + show(value_) + " (only with " + list + ")");
        return false;
    }

private:
    Obj& obj_;
    std::string key_, value_;
    bool quote_;
};

// ---- Names ---------------------------------------------------------------------------------

const Names<LinesSource> kLinesSources = {{"automatic", LinesSource::Automatic},
                                          {"seeds", LinesSource::Seeds},
                                          {"file", LinesSource::File},
                                          {"pathlines", LinesSource::Pathlines}};
const Names<TemporalSeeding> kTemporal = {{"coherent", TemporalSeeding::Coherent},
                                          {"independent", TemporalSeeding::Independent}};
const Names<InitialLines> kInitial = {{"centre", InitialLines::Centre},
                                      {"center", InitialLines::Centre},
                                      {"seeds", InitialLines::Seeds},
                                      {"none", InitialLines::None}};
const Names<LineScore> kScores = {{"accumulated", LineScore::Accumulated},
                                  {"mean", LineScore::Mean}};
const Names<Integrator> kIntegrators = {{"dp54", Integrator::DormandPrince54},
                                        {"dopri5", Integrator::DormandPrince54},
                                        {"rk4", Integrator::Rk4},
                                        {"rk4-angle", Integrator::Rk4AngleAdaptive}};
const Names<Direction> kDirections = {
    {"both", Direction::Both}, {"forward", Direction::Forward}, {"backward", Direction::Backward}};
const Names<VideoFormat> kVideoFormats = {{"mp4", VideoFormat::Mp4}, {"webm", VideoFormat::Webm}};
const Names<RenderMode> kModes = {{"trace", RenderMode::Trace},
                                  {"coherence_slice", RenderMode::CoherenceSlice},
                                  {"coherence_volume", RenderMode::CoherenceVolume},
                                  {"blend", RenderMode::Blend}};
const char* const kAxisNames[3] = {"x", "y", "z"};

bool mode_draws_trace(RenderMode m) { return m == RenderMode::Trace || m == RenderMode::Blend; }
bool mode_needs_coherence(RenderMode m) { return m != RenderMode::Trace; }

std::string lower_extension(const std::string& path) {
    std::string ext = fs::path(path).extension().string();
    for (char& ch : ext) ch = static_cast<char>(std::tolower(static_cast<unsigned char>(ch)));
    return ext;
}

// ---- Sections ------------------------------------------------------------------------------

void check_field_source(Checker& c, const std::string& ptr, const FieldSpec& f) {
    if (is_builtin_name(f.source)) {
        try {
            const BuiltinSpec b = parse_builtin_spec(f.source);
            const auto field = make_analytic_field(b.name, b.params);
            const int n = field->default_resolution();
            const Dims d = b.dims.x > 0 ? b.dims : Dims{n, n, n};
            const double bytes = double(d.count()) * 3 * sizeof(float);
            if (bytes > double(f.max_memory)) {
                c.error(ptr, "a " + std::to_string(d.x) + " x " + std::to_string(d.y) + " x " +
                                 std::to_string(d.z) + " grid needs " + num(bytes) +
                                 " bytes, more than max_memory (" + std::to_string(f.max_memory) +
                                 ")");
            }
        } catch (const Error& e) {
            c.error(ptr, e.what());
        }
        return;
    }
    const std::string ext = lower_extension(f.source);
    if (ext == ".raw") {
        c.error(ptr,
                "headerless .raw files need a layout that spec version 1 cannot give; convert "
                "to .vti or .nrrd (or describe it with a .nhdr header)");
    } else if (ext != ".vtk" && ext != ".vti" && ext != ".vtr" && ext != ".vts" && ext != ".vtu" &&
               ext != ".nrrd" && ext != ".nhdr" && ext != ".vec") {
        c.error(ptr, in_quotes(f.source) +
                         " is neither builtin:NAME nor a file ending in .vtk, .vti, .vtr, .vts, "
                         ".vtu, .nrrd, .nhdr or .vec");
    }
}

// field.resample: {"dims": [NX, NY, NZ]} (a fixed grid) or {"max_points": N} (a cap on the
// automatic one), not both.
void check_resample(Checker& c, const Json* v, const std::string& ptr, ResampleOptions* r) {
    const Json* j = object_or_null(c, v, ptr);
    if (!j) return;
    Obj o(c, *j, ptr);
    const Json* d = o.get("dims");
    const Json* m = o.get("max_points");
    if (d && m) {
        c.error(o.at("max_points"), "give dims (a fixed grid) or max_points, not both");
    } else if (d) {
        read_dims(c, *d, o.at("dims"), 1, 4096, false, &r->dims);
    } else if (m) {
        std::int64_t n = 0;
        if (read_integer(c, *m, o.at("max_points"), 8, std::int64_t(1) << 34, &n)) {
            r->max_points = std::uint64_t(n);
        }
    }
    o.finish();
}

// field.times: the steps' times, finite and strictly increasing.
void check_times(Checker& c, const Json& v, const std::string& ptr, std::vector<double>* out) {
    if (!v.is_array() || v.empty() || v.size() > 100000) {
        c.error(ptr, "expected a list of 1 to 100000 times, got " + describe(v));
        return;
    }
    std::vector<double> times;
    bool ok = true;
    for (std::size_t i = 0; i < v.size(); ++i) {
        double t = 0;
        if (!read_number(c, v[i], child(ptr, i), kAnyFinite, &t)) {
            ok = false;
            continue;
        }
        if (!times.empty() && !(t > times.back())) {
            c.error(child(ptr, i), num(t) + " is not after " + num(times.back()) +
                                       ": the steps' times must increase");
            ok = false;
        }
        times.push_back(t);
    }
    if (ok) *out = std::move(times);
}

// field.series: a glob ("data/flow_*.vti"), a .pvd collection, or a list of files.
void check_series(Checker& c, const Json& v, const std::string& ptr, SeriesSource* s) {
    auto has_wildcard = [](const std::string& p) {
        return p.find_first_of("*?[") != std::string::npos;
    };
    auto check_step_file = [&](const std::string& p, const std::string& where) {
        if (is_builtin_name(p)) {
            c.error(where, "a series of builtin fields is field.source with field.times");
            return;
        }
        FieldSpec one;
        one.source = p;
        Checker inner;
        check_field_source(inner, where, one);
        for (SpecError& e : inner.errors) c.error(e.pointer, e.message);
    };
    if (v.is_string()) {
        const std::string& p = v.get_ref<const std::string&>();
        if (p.empty()) {
            c.error(ptr, "must not be empty");
        } else if (lower_extension(p) == ".pvd") {
            *s = {SeriesKind::Pvd, p, {}, {}};
        } else if (has_wildcard(p)) {
            *s = {SeriesKind::Glob, p, {}, {}};
            // The steps' format, where the pattern's extension is plain.
            if (const std::string ext = lower_extension(p); !ext.empty() && !has_wildcard(ext))
                check_step_file(p, ptr);
        } else {
            c.error(ptr, in_quotes(p) +
                             " is neither a glob (with * or ?) nor a .pvd collection; one field "
                             "is field.source, several files a list");
        }
        return;
    }
    if (!v.is_array() || v.empty() || v.size() > 100000) {
        c.error(ptr, "expected a glob, a .pvd or a list of 1 to 100000 files, got " + describe(v));
        return;
    }
    SeriesSource list{SeriesKind::List, "", {}, {}};
    bool ok = true;
    for (std::size_t i = 0; i < v.size(); ++i) {
        std::string f;
        if (!read_string(c, v[i], child(ptr, i), true, &f)) {
            ok = false;
            continue;
        }
        check_step_file(f, child(ptr, i));
        list.files.push_back(f);
    }
    if (ok) *s = std::move(list);
}

void check_field(Checker& c, const Json* v, FieldSpec* f) {
    const std::string ptr = "/field";
    if (v && v->is_string()) {  // shorthand: "field": "builtin:tornado:64"
        if (read_string(c, *v, ptr, true, &f->source)) check_field_source(c, ptr, *f);
        return;
    }
    if (v && !v->is_object()) {
        c.error(ptr, "expected a field name or an object, got " + describe(*v));
        return;
    }
    Obj o(c, v ? *v : empty_object(), ptr);
    const Json* series = o.get("series");
    if (series) {
        f->source.clear();  // the first step's file, once resolve_field_series found it
        o.forbid("source", "give source (one field) or series (a time series), not both");
        check_series(c, *series, o.at("series"), &f->series);
    }
    const bool source_ok = series || !o.has("source") || o.string("source", true, &f->source);
    const bool builtin = !series && source_ok && is_builtin_name(f->source);
    if (builtin) {
        o.forbid("array", "builtin fields have one vector array; array is for files");
    } else {
        o.string("array", false, &f->array);
    }
    if (const Json* m = o.get("max_memory")) read_bytes(c, *m, o.at("max_memory"), &f->max_memory);
    if (builtin) {
        o.forbid("resample",
                 "builtin fields are sampled on their own grid; resample is for "
                 "curvilinear and unstructured files");
    } else if (const Json* r = o.get("resample")) {
        check_resample(c, r, o.at("resample"), &f->resample);
    }
    std::vector<double> times;
    const Json* tj = o.get("times");
    if (tj) check_times(c, *tj, o.at("times"), &times);
    o.finish();
    if (!series && source_ok) check_field_source(c, o.at("source"), *f);
    if (!tj) return;
    const std::string tptr = o.at("times");
    if (builtin && source_ok) {
        // A builtin field at several values of its time parameter.
        f->series = {SeriesKind::Builtin, f->source, {}, times};
        try {
            const BuiltinSpec b = parse_builtin_spec(f->source);
            const std::vector<std::string> timed = builtin_fields_with_param("t");
            if (std::find(timed.begin(), timed.end(), b.name) == timed.end()) {
                std::string list;
                for (const std::string& n : timed) list += (list.empty() ? "" : ", ") + n;
                c.error(tptr,
                        "builtin:" + b.name +
                            " has no time parameter t; a builtin series varies t of: " + list);
            } else if (b.params.count("t")) {
                c.error(o.at("source"), "sets t, which field.times gives each step");
            }
        } catch (const Error&) {
            // check_field_source reported it
        }
    } else if (f->series.kind == SeriesKind::Pvd) {
        c.error(tptr,
                "a .pvd gives its steps' times (timestep); times is for files that carry "
                "none");
    } else if (f->is_series()) {
        f->series.times = times;
        if (f->series.kind == SeriesKind::List && !times.empty() &&
            times.size() != f->series.files.size())
            c.error(tptr, std::to_string(times.size()) + " times for " +
                              std::to_string(f->series.files.size()) +
                              " files: give one time per step");
    } else if (!series) {
        c.error(tptr,
                "has no effect on one field: times is for a series (field.series, or a "
                "builtin source with a time parameter)");
    }
}

bool read_points(Checker& c, const Json& v, const std::string& ptr, std::vector<Vec3>* out) {
    if (!v.is_array()) {
        c.error(ptr, "expected a list of [x, y, z] points, got " + describe(v));
        return false;
    }
    if (v.empty() || v.size() > kMaxSeeds) {
        c.error(ptr, std::to_string(v.size()) + " points; need 1 to " + std::to_string(kMaxSeeds));
        return false;
    }
    out->clear();
    bool ok = true;
    for (std::size_t i = 0; i < v.size(); ++i) {
        Vec3 p;
        if (read_vec3(c, v[i], child(ptr, i), false, &p))
            out->push_back(p);
        else
            ok = false;
    }
    return ok;
}

// `pathlines`: integrated in time, without cell-face steps.
void check_integration(Checker& c, const Json* v, const std::string& ptr, IntegrationOptions* o,
                       Length* max_length, bool pathlines) {
    const Json* j = object_or_null(c, v, ptr);
    if (!j) return;
    Obj ob(c, *j, ptr);
    ob.choice("integrator", kIntegrators, &o->integrator);
    Variant var(ob, "integrator", std::string(to_string(o->integrator)));
    const bool adaptive = o->integrator != Integrator::Rk4;
    if (var.use("tolerance", {"dp54"})) ob.number("tolerance", left_open(0, 1), &o->abs_tolerance);
    if (var.use("rel_tolerance", {"dp54"})) ob.number("rel_tolerance", kUnit, &o->rel_tolerance);
    double step = o->initial_step;
    const bool step_given = ob.number("step", kStepCells, &step);
    bool steps_ok = true;
    if (var.use("min_step", {"dp54", "rk4-angle"}))
        steps_ok &= !ob.has("min_step") || ob.number("min_step", kStepCells, &o->min_step);
    if (var.use("max_step", {"dp54", "rk4-angle"}))
        steps_ok &= !ob.has("max_step") || ob.number("max_step", kStepCells, &o->max_step);
    if (pathlines)
        ob.forbid("cell_steps",
                  "has no effect with lines source \"pathlines\" (steps are in time, and end "
                  "where the time range does)");
    else if (var.use("cell_steps", {"dp54"}))
        ob.boolean("cell_steps", &o->cell_steps);
    bool angles_ok = true;
    if (var.use("max_angle_deg", {"rk4-angle"}))
        angles_ok &=
            !ob.has("max_angle_deg") || ob.number("max_angle_deg", kAngleDeg, &o->max_angle_deg);
    if (var.use("min_angle_deg", {"rk4-angle"}))
        angles_ok &=
            !ob.has("min_angle_deg") || ob.number("min_angle_deg", kAngleDeg, &o->min_angle_deg);
    ob.choice("direction", kDirections, &o->direction);
    bool time = !o->normalize;
    if (pathlines)
        ob.forbid("time",
                  "has no effect with lines source \"pathlines\": they are integrated in time");
    else if (ob.boolean("time", &time))
        o->normalize = !time;
    ob.integer("max_steps", 1, 100000000, &o->max_steps);
    if (const Json* m = ob.get("max_length")) {
        if (read_length(c, *m, ob.at("max_length"), kNonNegative, RelativeTo::Grid, max_length) &&
            max_length->unit == LengthUnit::World)
            o->max_length = max_length->value;
    }
    ob.number("critical_speed", Range{0, 1, false, true}, &o->critical_speed);
    ob.integer("loop_visits", 1, 1000000, &o->loop_visits);
    ob.finish();

    if (adaptive && steps_ok) {
        if (o->min_step > o->max_step) {
            c.error(ob.at("min_step"),
                    num(o->min_step) + " exceeds max_step (" + num(o->max_step) + ")");
        } else if (step_given && !(step >= o->min_step && step <= o->max_step)) {
            c.error(ob.at("step"), num(step) + " is not in [min_step, max_step] = [" +
                                       num(o->min_step) + ", " + num(o->max_step) + "]");
        } else if (!step_given) {
            step = std::clamp(step, o->min_step, o->max_step);
        }
    }
    // The fixed step is capped by max_step inside the integrator; rk4 has no max_step key, so
    // the step the spec asks for is the step it gets.
    if (!adaptive) o->max_step = std::max(o->max_step, step);
    o->initial_step = o->fixed_step = step;
    if (angles_ok && o->integrator == Integrator::Rk4AngleAdaptive &&
        o->min_angle_deg >= o->max_angle_deg) {
        c.error(ob.at("min_angle_deg"), num(o->min_angle_deg) + " is not below max_angle_deg (" +
                                            num(o->max_angle_deg) + ")");
    }
}

void check_lines(Checker& c, const Json* v, LinesSpec* l) {
    const std::string ptr = "/lines";
    const Json* j = object_or_null(c, v, ptr);
    if (!j) return;
    Obj o(c, *j, ptr);
    o.choice("source", kLinesSources, &l->source);
    Variant var(o, "source", std::string(to_string(l->source)));
    SeedingOptions& s = l->seeding;
    const bool pathlines = l->source == LinesSource::Pathlines;
    // Pathlines without seeds start from the automatic seeding of the field at the release
    // time: the seeding keys apply to them too.
    const bool pathline_seeds = pathlines && o.has("seeds");
    const bool automatic = l->source == LinesSource::Automatic || (pathlines && !pathline_seeds);
    auto seeding = [&](std::string_view key) {
        if (pathline_seeds) {
            o.forbid(key,
                     "has no effect: the pathlines start from the given seeds (leave seeds out "
                     "to seed them automatically)");
            return false;
        }
        return var.use(key, {"automatic", "pathlines"});
    };

    if (seeding("theta_deg")) o.number("theta_deg", kThetaDeg, &s.theta_deg);
    if (var.use("temporal", {"automatic"})) o.choice("temporal", kTemporal, &l->temporal);
    bool initial_given = false;
    if (var.use("initial", {"automatic"})) {
        initial_given = o.has("initial");
        if (!o.choice("initial", kInitial, &s.initial)) initial_given = false;
        // Seeds without an explicit initial set mean "start from these", as --seed does.
        if (!o.has("initial") && o.has("seeds")) s.initial = InitialLines::Seeds;
    }
    // K bounds follow an explicit k_initial unless given (as `tracevol seed` does).
    bool k_ok = true, k_min_given = false, k_max_given = false;
    if (seeding("k_initial"))
        k_ok &= !o.has("k_initial") || o.integer("k_initial", 1, 10000000, &s.k_initial);
    if (seeding("k_min")) {
        k_min_given = o.has("k_min");
        k_ok &= !k_min_given || o.integer("k_min", 1, 10000000, &s.k_min);
    }
    if (seeding("k_max")) {
        k_max_given = o.has("k_max");
        k_ok &= !k_max_given || o.integer("k_max", 1, 10000000, &s.k_max);
    }
    if (!k_min_given) s.k_min = std::min(s.k_min, s.k_initial);
    if (!k_max_given) s.k_max = std::max(s.k_max, s.k_initial);
    if (seeding("k_factor")) o.number("k_factor", closed(1, 100), &s.k_factor);
    if (seeding("k_improvement")) o.number("k_improvement", kUnit, &s.k_improvement);
    if (seeding("insert_per_iteration"))
        o.integer("insert_per_iteration", 1, 1000, &s.insert_per_iteration);
    if (seeding("score")) o.choice("score", kScores, &s.score);
    if (seeding("every_candidate")) {
        bool every = !s.skip_crossed;
        o.boolean("every_candidate", &every);
        s.skip_crossed = !every;
    }
    if (seeding("max_lines")) o.integer("max_lines", 0, 1000000, &s.max_lines);
    if (seeding("min_lines")) o.integer("min_lines", 0, 1000000, &s.min_lines);
    if (seeding("max_iterations")) o.integer("max_iterations", 1, 100000000, &s.max_iterations);
    if (seeding("max_seconds")) o.number("max_seconds", closed(0, 1e7), &s.max_seconds);
    if (seeding("min_length_voxels"))
        o.number("min_length_voxels", closed(0, 1e6), &s.min_length_voxels);
    if (seeding("min_spacing_voxels"))
        o.number("min_spacing_voxels", closed(0, 1e6), &s.min_spacing_voxels);
    if (automatic && k_ok) {
        if (s.k_min > s.k_max) {
            c.error(o.at("k_min"),
                    std::to_string(s.k_min) + " exceeds k_max (" + std::to_string(s.k_max) + ")");
        } else if (!(s.k_initial >= s.k_min && s.k_initial <= s.k_max)) {
            c.error(o.at("k_initial"),
                    std::to_string(s.k_initial) + " is not in [k_min, k_max] = [" +
                        std::to_string(s.k_min) + ", " + std::to_string(s.k_max) + "]");
        }
    }

    // seeds: the lines of source "seeds", or the initial set of automatic seeding.
    const std::string seeds_ptr = o.at("seeds");
    if (l->source == LinesSource::Seeds) {
        if (const Json* p = o.get("seeds"))
            read_points(c, *p, seeds_ptr, &l->seeds);
        else
            c.error(seeds_ptr, "missing: source \"seeds\" needs a list of [x, y, z] points");
    } else if (pathlines) {
        if (const Json* p = o.get("seeds")) read_points(c, *p, seeds_ptr, &l->seeds);
    } else if (automatic && s.initial == InitialLines::Seeds) {
        if (const Json* p = o.get("seeds"))
            read_points(c, *p, seeds_ptr, &s.seeds);
        else if (initial_given)
            c.error(seeds_ptr, "missing: initial \"seeds\" needs a list of [x, y, z] points");
    } else if (automatic) {
        o.forbid("seeds", "has no effect with initial " + in_quotes(to_string(s.initial)) +
                              " (only with initial \"seeds\")");
    } else {
        o.forbid("seeds",
                 "has no effect with source \"file\" (only with \"seeds\", \"pathlines\", "
                 "or \"automatic\" with initial \"seeds\")");
    }
    if (var.use("release_time", {"pathlines"})) {
        double t = 0;
        if (o.number("release_time", kAnyFinite, &t)) l->release_time = t;
    }
    if (var.use("duration", {"pathlines"})) {
        double d = 0;
        if (o.number("duration", kPositive, &d)) l->duration = d;
    }

    if (var.use("file", {"file"})) {
        if (!o.has("file")) {
            c.error(o.at("file"), "missing: source \"file\" needs the path of a VTK POLYDATA file");
        } else if (o.string("file", true, &l->file) && lower_extension(l->file) != ".vtk") {
            c.error(o.at("file"), in_quotes(l->file) +
                                      " does not end in .vtk (VTK legacy POLYDATA, as `tracevol "
                                      "trace` writes)");
        }
    }
    // Pathlines run forward in time from the release unless asked otherwise.
    if (pathlines) l->integration.direction = Direction::Forward;
    if (var.use("integration", {"automatic", "seeds", "pathlines"}))
        check_integration(c, o.get("integration"), o.at("integration"), &l->integration,
                          &l->max_length, pathlines);
    s.integration = l->integration;
    o.finish();
}

// Pathlines on a builtin time-varying field: its time range is known now (a file's, when it
// is read).
// A builtin time-varying field's range is its formula's; a series' is its steps' times, which
// resolve_field_series checks once it has found them.
void check_release_time(Checker& c, const RenderSpec& spec) {
    const LinesSpec& l = spec.lines;
    if (l.source != LinesSource::Pathlines || !l.release_time || spec.field.is_series() ||
        !is_builtin_name(spec.field.source))
        return;
    try {
        const BuiltinSpec b = parse_builtin_spec(spec.field.source);
        if (!is_time_dependent_builtin(b.name)) return;
        const TimeRange r = make_analytic_time_field(b)->time_range();
        if (!r.contains(*l.release_time)) {
            c.error("/lines/release_time", num(*l.release_time) +
                                               " is outside the field's time range [" +
                                               num(r.begin) + ", " + num(r.end) + "]");
        }
    } catch (const Error&) {
        // A bad builtin name: check_field reported it.
    }
}

struct VolumesGiven {
    bool coherence = false, trace = false;
};

VolumesGiven check_volumes(Checker& c, const Json* v, VolumesSpec* vol) {
    VolumesGiven given;
    const std::string ptr = "/volumes";
    const Json* j = object_or_null(c, v, ptr);
    if (!j) return given;
    Obj o(c, *j, ptr);
    if (const Json* x = o.get("coherence")) {
        given.coherence = true;
        read_dims(c, *x, o.at("coherence"), 2, kMaxVolume, true, &vol->coherence);
        vol->coherence_longest = x->is_number() && vol->coherence.x > 0;
    }
    if (const Json* x = o.get("trace")) {
        given.trace = true;
        read_dims(c, *x, o.at("trace"), 2, kMaxVolume, false, &vol->trace);
        vol->trace_longest = x->is_number();
    }
    o.finish();
    return given;
}

void check_camera(Checker& c, const Json* v, const std::string& ptr, ViewSpec* vs) {
    Camera& cam = vs->view.camera;
    vs->camera_given = false;
    if (!v) return;
    const Json* j = object_or_null(c, v, ptr);
    if (!j) return;
    Obj o(c, *j, ptr);
    const bool has_eye = o.has("eye"), has_target = o.has("target");
    o.number("fov_deg", kFovDeg, &cam.fov_deg);
    if (has_eye && has_target) {
        bool ok = o.vec3("eye", false, &cam.eye);
        ok &= o.vec3("target", false, &cam.target);
        const bool up_ok = !o.has("up") || o.vec3("up", true, &cam.up);
        if (ok && cam.eye == cam.target) {
            c.error(o.at("eye"), vec_text(cam.eye) + " is the target too: no view direction");
        } else if (ok && up_ok) {
            const Vec3 d = normalize(cam.target - cam.eye);
            if (length(cross(d, normalize(cam.up))) < 1e-6)
                c.error(o.at("up"), vec_text(cam.up) + " is parallel to the view direction");
        }
        vs->camera_given = true;
    } else if (has_eye || has_target) {
        o.get(has_eye ? "eye" : "target");
        o.get("up");
        c.error(o.at(has_eye ? "target" : "eye"),
                "missing: eye and target go together (leave both out for the default view "
                "of the field's box)");
    } else {
        o.forbid("up", "has no effect without eye and target (the default view has +z up)");
    }
    o.finish();
}

void check_appearance(Checker& c, const Json& v, const std::string& ptr, AppearanceSpec* a) {
    if (v.is_string()) {
        try {
            a->builtin = parse_appearance(v.get<std::string>(), ptr);
        } catch (const Error& e) {
            c.error(ptr, e.message());
        }
        return;
    }
    if (!v.is_object()) {
        c.error(ptr, "expected an appearance name or {\"file\", \"dims\"}, got " + describe(v));
        return;
    }
    Obj o(c, v, ptr);
    if (!o.has("file"))
        c.error(o.at("file"), "missing: the path of a raw RGBA8 or an NRRD texture");
    o.string("file", true, &a->file);
    // An NRRD header gives the sizes; dims, when given anyway, must agree (check_spec_files).
    if (const Json* d = o.get("dims"))
        read_dims(c, *d, o.at("dims"), 1, kMaxTexture, false, &a->file_dims);
    else if (!is_nrrd_appearance(a->file))
        c.error(o.at("dims"),
                "missing: the texture's [NX, NY, NZ] (NZ runs along the line); only NRRD files "
                "(.nrrd, .nhdr) give them in their header");
    o.finish();
}

void check_lighting(Checker& c, const Json& v, const std::string& ptr, RaycastView* view) {
    if (v.is_boolean()) {
        view->lighting = v.get<bool>();
        return;
    }
    if (!v.is_object()) {
        c.error(ptr, "expected true, false or an object, got " + describe(v));
        return;
    }
    Obj o(c, v, ptr);
    view->lighting = true;  // an object means lighting, unless it says enabled: false
    o.boolean("enabled", &view->lighting);
    Variant var(o, "enabled", view->lighting ? "true" : "false", false);
    if (var.use("light_dir", {"true"})) o.vec3("light_dir", true, &view->light_dir);
    if (var.use("ambient", {"true"})) o.number("ambient", kPhong, &view->ambient);
    if (var.use("diffuse", {"true"})) o.number("diffuse", kPhong, &view->diffuse);
    if (var.use("specular", {"true"})) o.number("specular", kPhong, &view->specular);
    if (var.use("shininess", {"true"})) o.number("shininess", kShininess, &view->shininess);
    o.finish();
}

void check_clip_planes(Checker& c, const Json& v, const std::string& ptr,
                       std::vector<ClipPlane>* planes, std::vector<Length>* offsets) {
    if (!v.is_array()) {
        c.error(ptr, "expected a list of {\"normal\", \"offset\"}, got " + describe(v));
        return;
    }
    if (v.size() > std::size_t(kMaxClipPlanes)) {
        c.error(ptr,
                std::to_string(v.size()) + " planes; at most " + std::to_string(kMaxClipPlanes));
        return;
    }
    planes->clear();
    offsets->clear();
    for (std::size_t i = 0; i < v.size(); ++i) {
        const std::string p = child(ptr, i);
        const Json* j = object_or_null(c, &v[i], p);
        if (!j) continue;
        Obj o(c, *j, p);
        ClipPlane plane;
        Length offset;
        o.vec3("normal", true, &plane.normal);
        if (const Json* f = o.get("offset")) {
            if (read_length(c, *f, o.at("offset"), kAnyFinite, RelativeTo::Volume, &offset) &&
                offset.unit == LengthUnit::World)
                plane.offset = offset.value;
        }
        o.finish();
        planes->push_back(plane);
        offsets->push_back(offset);
    }
}

void check_background(Checker& c, const Json& v, const std::string& ptr, double* rgba) {
    if (!v.is_array() || (v.size() != 3 && v.size() != 4)) {
        c.error(ptr, "expected [r, g, b] or [r, g, b, a] in [0, 1], got " + describe(v));
        return;
    }
    double out[4] = {0, 0, 0, 1};
    bool ok = true;
    for (std::size_t i = 0; i < v.size(); ++i)
        ok &= read_number(c, v[i], child(ptr, i), kUnit, &out[i]);
    if (ok) std::copy(out, out + 4, rgba);
}

void check_slice(Checker& c, const Json& v, const std::string& ptr, ViewSpec* vs) {
    if (!v.is_object()) {
        c.error(ptr, "expected {\"axis\", \"position\"}, got " + describe(v));
        return;
    }
    Obj o(c, v, ptr);
    if (const Json* a = o.get("axis")) {
        const std::string p = o.at("axis");
        bool ok = false;
        if (a->is_string()) {
            for (int i = 0; i < 3; ++i) {
                if (a->get_ref<const std::string&>() == kAxisNames[i]) {
                    vs->view.slice_axis = i;
                    ok = true;
                }
            }
        } else if (a->is_number_integer() && a->get<std::int64_t>() >= 0 &&
                   a->get<std::int64_t>() <= 2) {
            vs->view.slice_axis = a->get<int>();
            ok = true;
        }
        if (!ok) c.error(p, "expected \"x\", \"y\", \"z\" or 0, 1, 2, got " + describe(*a));
    }
    // A world coordinate, or "N%" of the box along the axis (VisIt's slice "Percent").
    if (const Json* pos = o.get("position")) {
        const std::string ptr = o.at("position");
        if (pos->is_string()) {
            const std::string& text = pos->get_ref<const std::string&>();
            double x = 0;
            const auto parsed = std::from_chars(text.data(), text.data() + text.size(), x,
                                                std::chars_format::general);
            std::string rest(parsed.ptr, text.data() + text.size());
            while (!rest.empty() && rest.front() == ' ') rest.erase(0, 1);
            if (parsed.ec != std::errc() || parsed.ptr == text.data() || rest != "%" ||
                !std::isfinite(x)) {
                c.error(ptr,
                        "expected a world coordinate or \"N%\" of the box along the axis, "
                        "got " +
                            describe(*pos));
            } else if (!closed(0, 100).contains(x)) {
                c.error(ptr, num(x) + " is not in [0, 100] (" + in_quotes(text) + ")");
            } else {
                vs->slice_position_percent = x;
                vs->slice_position_given = true;
            }
        } else if (read_number(c, *pos, ptr, kAnyFinite, &vs->view.slice_position)) {
            vs->slice_position_given = true;
        }
    }
    o.finish();
}

bool valid_view_name(const std::string& name) {
    if (name.empty() || name.size() > 64) return false;
    return std::all_of(name.begin(), name.end(), [](char ch) {
        return std::isalnum(static_cast<unsigned char>(ch)) || ch == '_' || ch == '-';
    });
}

void check_view(Checker& c, const Json& v, const std::string& ptr, ViewSpec* vs) {
    const Json* j = object_or_null(c, &v, ptr);
    if (!j) return;
    Obj o(c, *j, ptr);
    RaycastView& view = vs->view;
    if (o.string("name", true, &vs->name) && !valid_view_name(vs->name)) {
        c.error(o.at("name"), in_quotes(vs->name) +
                                  " is not 1 to 64 letters, digits, '_' or '-' (it names files)");
    }
    check_camera(c, o.get("camera"), o.at("camera"), vs);
    o.choice("mode", kModes, &view.mode);
    Variant var(o, "mode", std::string(to_string(view.mode)));

    if (var.use("appearance", {"trace", "blend"})) {
        if (const Json* a = o.get("appearance"))
            check_appearance(c, *a, o.at("appearance"), &vs->appearance);
    }
    bool thickness_ok = true;
    if (var.use("thickness", {"trace", "blend"})) {
        if (const Json* t = o.get("thickness"))
            thickness_ok = read_length(c, *t, o.at("thickness"), kPositive, RelativeTo::Volume,
                                       &vs->thickness);
    }
    if (var.use("fade", {"trace", "blend"})) {
        if (const Json* f = o.get("fade")) {
            // Checked against thickness here when both are in one unit, else once resolved.
            if (read_length(c, *f, o.at("fade"), kNonNegative, RelativeTo::Volume, &vs->fade) &&
                thickness_ok && vs->fade.unit == vs->thickness.unit &&
                vs->fade.value > vs->thickness.value) {
                c.error(o.at("fade"), length_json(vs->fade).dump() + " is not in [0, " +
                                          length_json(vs->thickness).dump() +
                                          "] (at most thickness)");
            }
        } else {
            // A hard edge, anti-aliased over each sample's pixel footprint: sharp at every
            // zoom (a world-scale default such as T/2 looks out of focus in close-ups).
            vs->fade = {0, vs->thickness.unit};
        }
    }
    if (vs->thickness.unit == LengthUnit::World) view.thickness = vs->thickness.value;
    if (vs->fade.unit == LengthUnit::World) view.fade = vs->fade.value;
    bool halo_given = false;
    if (var.use("halo", {"trace", "blend"})) halo_given = o.boolean("halo", &view.halo);
    if (var.use("l_offset", {"trace", "blend"})) o.number("l_offset", kLOffset, &view.l_offset);
    if (var.use("l_repeat", {"trace", "blend"})) o.number("l_repeat", kLRepeat, &view.l_repeat);
    if (var.use("lighting", {"trace", "blend"})) {
        if (const Json* l = o.get("lighting")) check_lighting(c, *l, o.at("lighting"), &view);
    }
    if (const Json* p = o.get("clip_planes"))
        check_clip_planes(c, *p, o.at("clip_planes"), &view.clip_planes, &vs->clip_offsets);
    if (var.use("depth_cue", {"trace", "coherence_volume", "blend"}))
        o.number("depth_cue", kUnit, &view.depth_cue);
    if (const Json* b = o.get("background"))
        check_background(c, *b, o.at("background"), view.background);
    // On a light background tubes default to halos, which darken them towards their edges, so
    // that overlapping tubes stay apart and pale appearances keep an outline (unset, the
    // tornado's strips were light gray on white, none darker than 96). On a dark one a halo
    // would fade them into it.
    if (!halo_given && mode_draws_trace(view.mode)) {
        const double* bg = view.background;
        view.halo = 0.2126 * bg[0] + 0.7152 * bg[1] + 0.0722 * bg[2] >= 0.5 || bg[3] < 0.5;
    }
    if (var.use("step_voxels", {"trace", "coherence_volume", "blend"}))
        o.number("step_voxels", kStepVoxels, &view.step_voxels);
    if (var.use("slice", {"coherence_slice"})) {
        if (const Json* s = o.get("slice")) check_slice(c, *s, o.at("slice"), vs);
    }
    if (var.use("coherence_k", {"coherence_volume", "blend"}))
        o.number("coherence_k", kCoherenceK, &view.coherence_k);
    if (var.use("distance_scale", {"coherence_slice", "coherence_volume", "blend"}))
        if (const Json* d = o.get("distance_scale")) {
            if (read_length(c, *d, o.at("distance_scale"), kPositive, RelativeTo::Volume,
                            &vs->distance_scale) &&
                vs->distance_scale.unit == LengthUnit::World)
                view.distance_scale = vs->distance_scale.value;
        }
    o.finish();
}

void check_views(Checker& c, const Json* v, std::vector<ViewSpec>* views) {
    const std::string ptr = "/views";
    views->assign(1, ViewSpec{});
    (*views)[0].name = "view0";
    if (!v) return;
    if (!v->is_array()) {
        c.error(ptr, "expected a list of views, got " + describe(*v));
        return;
    }
    if (v->empty() || v->size() > std::size_t(kMaxViews)) {
        c.error(ptr, std::to_string(v->size()) + " views; need 1 to " + std::to_string(kMaxViews));
        return;
    }
    views->clear();
    for (std::size_t i = 0; i < v->size(); ++i) {
        ViewSpec vs;
        vs.name = "view" + std::to_string(i);
        check_view(c, (*v)[i], child(ptr, i), &vs);
        views->push_back(vs);
    }
    for (std::size_t i = 0; i < views->size(); ++i) {
        for (std::size_t k = 0; k < i; ++k) {
            if ((*views)[i].name == (*views)[k].name) {
                c.error(child(child(ptr, i), "name"),
                        in_quotes((*views)[i].name) + " is already the name of " + child(ptr, k));
                break;
            }
        }
    }
}

void check_animation(Checker& c, const Json* v, AnimationSpec* a) {
    const std::string ptr = "/animation";
    const Json* j = object_or_null(c, v, ptr);
    if (!j) return;
    Obj o(c, *j, ptr);
    a->frames_given = o.has("frames");
    o.integer("frames", 1, 100000, &a->frames);
    o.number("l_offset_per_frame", kLOffsetPerFrame, &a->l_offset_per_frame);
    o.number("orbit_deg_per_frame", kOrbitDeg, &a->orbit_deg_per_frame);
    o.vec3("orbit_axis", true, &a->orbit_axis);
    // time: "steps" (the series' step times) or {"from": T0, "to": T1}.
    if (const Json* t = o.get("time")) {
        const std::string tptr = o.at("time");
        if (t->is_string() && t->get_ref<const std::string&>() == "steps") {
            a->time = TimeMode::Steps;
        } else if (t->is_object()) {
            Obj r(c, *t, tptr);
            const bool from = r.has("from") && r.number("from", kAnyFinite, &a->time_from);
            const bool to = r.has("to") && r.number("to", kAnyFinite, &a->time_to);
            if (!r.has("from")) c.error(r.at("from"), "missing: the time of the first frame");
            if (!r.has("to")) c.error(r.at("to"), "missing: the time of the last frame");
            r.finish();
            if (from && to && !(a->time_to > a->time_from))
                c.error(r.at("to"),
                        num(a->time_to) + " is not after from (" + num(a->time_from) + ")");
            a->time = TimeMode::Range;
        } else {
            c.error(tptr, "expected \"steps\" or {\"from\": T0, \"to\": T1}, got " + describe(*t));
        }
    }
    const bool fps_given = o.has("frames_per_step");
    if (fps_given && !a->animates_time()) {
        o.forbid("frames_per_step", "has no effect without animation.time");
    } else {
        o.integer("frames_per_step", 1, 10000, &a->frames_per_step);
    }
    o.finish();
    if (a->time == TimeMode::Steps && a->frames_given)
        c.error(o.at("frames"),
                "follows from the series' steps and frames_per_step under time \"steps\" (for "
                "frames evenly spaced in time, give time {\"from\", \"to\"} and frames)");
    if (a->time == TimeMode::Range && a->frames_given && fps_given)
        c.error(o.at("frames_per_step"),
                "give frames (evenly spaced from from to to) or frames_per_step (per step "
                "interval), not both");
}

void check_video(Checker& c, const Json& v, const std::string& ptr,
                 std::optional<VideoSettings>* out) {
    if (v.is_null()) return;  // no video, as when the key is left out
    const Json* j = object_or_null(c, &v, ptr);
    if (!j) return;
    VideoSettings video;
    Obj o(c, *j, ptr);
    o.choice("format", kVideoFormats, &video.format);
    o.number("fps", kVideoFps, &video.fps);
    o.integer("quality", 0, 100, &video.quality);
    o.finish();
    *out = video;
}

void check_output(Checker& c, const Json* v, OutputSpec* out) {
    const std::string ptr = "/output";
    const Json* j = object_or_null(c, v, ptr);
    if (!j) return;
    Obj o(c, *j, ptr);
    const bool png_given = o.boolean("png", &out->png);
    const bool exr_given = o.boolean("exr", &out->exr);
    o.integer("width", 1, 8192, &out->width);
    o.integer("height", 1, 8192, &out->height);
    o.boolean("lines_vtk", &out->lines_vtk);
    o.boolean("coherence_vti", &out->coherence_vti);
    o.boolean("trace_vti", &out->trace_vti);
    const Json* video = o.get("video");
    const bool video_given = video && !video->is_null();  // even one with errors of its own
    if (video) check_video(c, *video, o.at("video"), &out->video);
    o.boolean("frames", &out->frames);
    o.finish();
    if (!out->frames) {
        // Only the videos keep the frames then: PNG and EXR frame files are not kept.
        if (!video_given)
            c.error(
                o.at("frames"),
                "false keeps no frame file, which only makes sense with a video (output.video)");
        for (auto [key, given, value] :
             {std::tuple{"png", png_given, out->png}, std::tuple{"exr", exr_given, out->exr}})
            if (given && value)
                c.error(o.at(key), "has no effect with frames false (only the videos are kept)");
    }
    // No frames is fine for a job that only wants lines or volumes (no GL context is made);
    // a spec that writes nothing at all is a mistake.
    if (!out->png && !out->exr && !out->video && !out->lines_vtk && !out->coherence_vti &&
        !out->trace_vti && !video_given)
        c.error(ptr,
                "png, exr, video, lines_vtk, coherence_vti and trace_vti are all off: nothing "
                "would be written");
}

// What a time animation asks of the other sections.
void check_time_animation(Checker& c, const RenderSpec& spec) {
    const AnimationSpec& a = spec.animation;
    if (a.animates_time() && !spec.field.is_series()) {
        c.error("/animation/time",
                "the field is not a series: give field.series (a glob, a list of files or a "
                ".pvd) or a builtin source with field.times");
    }
    if (a.animates_time() && spec.lines.source == LinesSource::File) {
        c.error("/lines/source",
                "a lines file holds the lines of one time; a time animation traces them at each "
                "frame's time (source \"automatic\" or \"seeds\")");
    }
}

void check_document(Checker& c, const Json& j, RenderSpec* spec) {
    if (!j.is_object()) {
        c.error("", "expected an object (a render spec), got " + describe(j));
        return;
    }
    Obj top(c, j, "");
    // Editors find the schema through "$schema"; it has no effect on the render.
    if (const Json* schema = top.get("$schema")) {
        std::string ignored;
        read_string(c, *schema, "/$schema", true, &ignored);
    }
    if (const Json* ver = top.get("version")) {
        int version = 0;
        if (read_int(c, *ver, "/version", std::numeric_limits<int>::min(),
                     std::numeric_limits<int>::max(), &version) &&
            version != kRenderSpecVersion) {
            c.error("/version", std::to_string(version) + " is not a version this build reads (" +
                                    std::to_string(kRenderSpecVersion) + ")");
        }
    } else {
        c.error("/version", "missing: a render spec starts with \"version\": " +
                                std::to_string(kRenderSpecVersion));
    }
    spec->version = kRenderSpecVersion;
    check_field(c, top.get("field"), &spec->field);
    check_lines(c, top.get("lines"), &spec->lines);
    check_release_time(c, *spec);
    const VolumesGiven given = check_volumes(c, top.get("volumes"), &spec->volumes);
    check_views(c, top.get("views"), &spec->views);
    check_animation(c, top.get("animation"), &spec->animation);
    check_output(c, top.get("output"), &spec->output);
    top.finish();

    check_time_animation(c, *spec);
    if (const Json* l = top.get("lines");
        l && l->is_object() && l->contains("temporal") && !spec->animation.animates_time())
        c.error("/lines/temporal", "has no effect without animation.time");
    if (given.coherence && !spec_uses_coherence_volume(*spec)) {
        c.error("/volumes/coherence",
                "has no effect: no stage uses the coherence volume (it is built for lines "
                "source \"automatic\" and \"pathlines\" without seeds, coherence and blend "
                "views, and output coherence_vti)");
    }
    if (given.trace && !spec_uses_trace_volume(*spec)) {
        c.error("/volumes/trace",
                "has no effect: no stage uses the trace volume (it is built for trace and "
                "blend views and output trace_vti)");
    }
}

// ---- Writing -------------------------------------------------------------------------------

Json vec_json(const Vec3& v) { return Json::array({v.x, v.y, v.z}); }
Json dims_json(const Dims& d) { return Json::array({d.x, d.y, d.z}); }

Json integration_json(const IntegrationOptions& o, bool pathlines = false) {
    Json j;
    j["integrator"] = std::string(to_string(o.integrator));
    if (o.integrator == Integrator::DormandPrince54) {
        j["tolerance"] = o.abs_tolerance;
        j["rel_tolerance"] = o.rel_tolerance;
    }
    j["step"] = o.integrator == Integrator::Rk4 ? o.fixed_step : o.initial_step;
    if (o.integrator != Integrator::Rk4) {
        j["min_step"] = o.min_step;
        j["max_step"] = o.max_step;
    }
    if (o.integrator == Integrator::DormandPrince54 && !pathlines) j["cell_steps"] = o.cell_steps;
    if (o.integrator == Integrator::Rk4AngleAdaptive) {
        j["max_angle_deg"] = o.max_angle_deg;
        j["min_angle_deg"] = o.min_angle_deg;
    }
    j["direction"] = std::string(to_string(o.direction));
    if (!pathlines) j["time"] = !o.normalize;
    j["max_steps"] = o.max_steps;
    j["max_length"] = o.max_length;  // lines_json writes the length as given over it
    j["critical_speed"] = o.critical_speed;
    j["loop_visits"] = o.loop_visits;
    return j;
}

Json points_json(const std::vector<Vec3>& points) {
    Json a = Json::array();
    for (const Vec3& p : points) a.push_back(vec_json(p));
    return a;
}

// The automatic seeding's keys after theta_deg and initial.
void seeding_json(const SeedingOptions& s, Json* out) {
    Json& j = *out;
    j["k_initial"] = s.k_initial;
    j["k_min"] = s.k_min;
    j["k_max"] = s.k_max;
    j["k_factor"] = s.k_factor;
    j["k_improvement"] = s.k_improvement;
    j["insert_per_iteration"] = s.insert_per_iteration;
    j["score"] = std::string(to_string(s.score));
    j["every_candidate"] = !s.skip_crossed;
    j["max_lines"] = s.max_lines;
    j["min_lines"] = s.min_lines;
    j["max_iterations"] = s.max_iterations;
    j["max_seconds"] = s.max_seconds;
    j["min_length_voxels"] = s.min_length_voxels;
    j["min_spacing_voxels"] = s.min_spacing_voxels;
}

Json lines_json(const LinesSpec& l, bool animates_time) {
    Json j;
    j["source"] = std::string(to_string(l.source));
    if (l.source == LinesSource::Automatic) {
        const SeedingOptions& s = l.seeding;
        j["theta_deg"] = s.theta_deg;
        if (animates_time)
            j["temporal"] = l.temporal == TemporalSeeding::Coherent ? "coherent" : "independent";
        j["initial"] = std::string(to_string(s.initial));
        if (s.initial == InitialLines::Seeds) j["seeds"] = points_json(s.seeds);
        seeding_json(s, &j);
        j["integration"] = integration_json(s.integration);
        j["integration"]["max_length"] = length_json(l.max_length);
    } else if (l.source == LinesSource::Seeds) {
        j["seeds"] = points_json(l.seeds);
        j["integration"] = integration_json(l.integration);
        j["integration"]["max_length"] = length_json(l.max_length);
    } else if (l.source == LinesSource::Pathlines) {
        if (!l.seeds.empty()) {
            j["seeds"] = points_json(l.seeds);
        } else {
            j["theta_deg"] = l.seeding.theta_deg;
            seeding_json(l.seeding, &j);
        }
        if (l.release_time) j["release_time"] = *l.release_time;
        if (l.duration) j["duration"] = *l.duration;
        j["integration"] = integration_json(l.integration, true);
        j["integration"]["max_length"] = length_json(l.max_length);
    } else {
        j["file"] = l.file;
    }
    return j;
}

Json view_json(const ViewSpec& vs) {
    const RaycastView& v = vs.view;
    Json j;
    j["name"] = vs.name;
    Json cam;
    if (vs.camera_given) {
        cam["eye"] = vec_json(v.camera.eye);
        cam["target"] = vec_json(v.camera.target);
        cam["up"] = vec_json(v.camera.up);
    }
    cam["fov_deg"] = v.camera.fov_deg;
    j["camera"] = cam;
    j["mode"] = std::string(to_string(v.mode));
    const bool trace = mode_draws_trace(v.mode);
    if (trace) {
        if (vs.appearance.file.empty()) {
            j["appearance"] = std::string(to_string(vs.appearance.builtin));
        } else {
            Json a = {{"file", vs.appearance.file}};
            if (vs.appearance.file_dims != Dims{0, 0, 0})  // NRRD: the header's, unless given
                a["dims"] = dims_json(vs.appearance.file_dims);
            j["appearance"] = a;
        }
        j["thickness"] = length_json(vs.thickness);
        j["fade"] = length_json(vs.fade);
        j["halo"] = v.halo;
        j["l_offset"] = v.l_offset;
        j["l_repeat"] = v.l_repeat;
        Json light;
        light["enabled"] = v.lighting;
        if (v.lighting) {
            light["light_dir"] = vec_json(v.light_dir);
            light["ambient"] = v.ambient;
            light["diffuse"] = v.diffuse;
            light["specular"] = v.specular;
            light["shininess"] = v.shininess;
        }
        j["lighting"] = light;
    }
    Json planes = Json::array();
    for (std::size_t i = 0; i < v.clip_planes.size(); ++i) {
        const Length offset =
            i < vs.clip_offsets.size() ? vs.clip_offsets[i] : Length{v.clip_planes[i].offset};
        planes.push_back(
            {{"normal", vec_json(v.clip_planes[i].normal)}, {"offset", length_json(offset)}});
    }
    j["clip_planes"] = planes;
    if (v.mode != RenderMode::CoherenceSlice) j["depth_cue"] = v.depth_cue;
    j["background"] =
        Json::array({v.background[0], v.background[1], v.background[2], v.background[3]});
    if (v.mode != RenderMode::CoherenceSlice) j["step_voxels"] = v.step_voxels;
    if (v.mode == RenderMode::CoherenceSlice) {
        Json s;
        s["axis"] = kAxisNames[std::clamp(v.slice_axis, 0, 2)];
        if (vs.slice_position_percent >= 0) {
            s["position"] = num(vs.slice_position_percent) + "%";
        } else if (vs.slice_position_given) {
            s["position"] = v.slice_position;
        }
        j["slice"] = s;
    }
    if (v.mode == RenderMode::CoherenceVolume || v.mode == RenderMode::Blend)
        j["coherence_k"] = v.coherence_k;
    if (mode_needs_coherence(v.mode)) j["distance_scale"] = length_json(vs.distance_scale);
    return j;
}

// Duplicate keys, found while parsing (JSON keeps the last one silently).
class DuplicateKeys {
public:
    explicit DuplicateKeys(std::vector<SpecError>* errors) : errors_(errors) {}

    bool operator()(int /*depth*/, Json::parse_event_t event, Json& parsed) {
        using E = Json::parse_event_t;
        switch (event) {
            case E::object_start:
                stack_.push_back({false, 0, {}, {}});
                break;
            case E::array_start:
                stack_.push_back({true, 0, {}, {}});
                break;
            case E::key: {
                Frame& f = stack_.back();
                f.key = parsed.get<std::string>();
                if (!f.keys.insert(f.key).second && errors_) {
                    errors_->push_back({pointer(),
                                        "duplicate key (JSON would keep the last "
                                        "one and ignore the others)"});
                }
                break;
            }
            case E::object_end:
            case E::array_end:
                stack_.pop_back();
                element_done();
                break;
            case E::value:
                element_done();
                break;
        }
        return true;
    }

private:
    struct Frame {
        bool array;
        std::size_t index;
        std::string key;
        std::set<std::string> keys;
    };

    void element_done() {
        if (!stack_.empty() && stack_.back().array) ++stack_.back().index;
    }
    std::string pointer() const {
        std::string p;
        for (const Frame& f : stack_) p = f.array ? child(p, f.index) : child(p, f.key);
        return p;
    }

    std::vector<SpecError>* errors_;
    std::vector<Frame> stack_;
};

// "NAME:line L, column C, byte B" of text[i] (line and column from 1, counting bytes as
// nlohmann does; the byte offset from 0, as at_byte() gives it).
std::string place_in_text(const std::string& name, std::string_view text, std::size_t i) {
    i = std::min(i, text.size());
    const std::size_t line = 1 + std::count(text.begin(), text.begin() + i, '\n');
    const std::size_t nl = i == 0 ? std::string_view::npos : text.rfind('\n', i - 1);
    const std::size_t column = i - (nl == std::string_view::npos ? 0 : nl + 1) + 1;
    return name + ":line " + std::to_string(line) + ", column " + std::to_string(column) +
           ", byte " + std::to_string(i);
}

// The bytes of the ill-formed sequence at text[i]: its first byte and the continuation bytes
// (0x80-0xbf) after it, at most four.
std::string_view bad_sequence(std::string_view text, std::size_t i) {
    std::size_t n = 1;
    while (n < 4 && i + n < text.size() && (static_cast<unsigned char>(text[i + n]) & 0xc0) == 0x80)
        ++n;
    return text.substr(i, n);
}

// nlohmann's message without "[json.exception.parse_error.101] parse error at line 1, column 2: "
// (we name the place ourselves).
std::string without_prefix(std::string what) {
    if (what.rfind("[json.exception.", 0) == 0) {
        if (const auto close = what.find("] "); close != std::string::npos)
            what = what.substr(close + 2);
    }
    if (what.rfind("parse error", 0) == 0) {
        if (const auto colon = what.find(": "); colon != std::string::npos)
            what = what.substr(colon + 2);
    }
    return what;
}

bool number_char(char ch) {
    return (ch >= '0' && ch <= '9') || ch == '-' || ch == '+' || ch == '.' || ch == 'e' ||
           ch == 'E';
}

std::string_view number_token(std::string_view text, std::size_t i) {
    std::size_t j = i;
    while (j < text.size() && number_char(text[j])) ++j;
    return text.substr(i, j - i);
}

// Whether a JSON number that from_chars finds out of range is too large (rather than too
// small, which nlohmann reads as 0): the sign of the decimal exponent of its first non-zero
// digit.
bool overflows(std::string_view number) {
    if (!number.empty() && number[0] == '-') number.remove_prefix(1);
    const std::size_t e = number.find_first_of("eE");
    const std::string_view mantissa = number.substr(0, e);
    long long exponent = 0;
    if (e != std::string_view::npos) {
        std::string_view x = number.substr(e + 1);
        const bool negative = !x.empty() && x[0] == '-';
        if (!x.empty() && (x[0] == '-' || x[0] == '+')) x.remove_prefix(1);
        for (char ch : x) exponent = std::min<long long>(exponent * 10 + (ch - '0'), 1LL << 40);
        if (negative) exponent = -exponent;
    }
    const std::size_t dot = mantissa.find('.');
    const std::string_view whole = mantissa.substr(0, dot);
    const std::size_t first = whole.find_first_not_of('0');
    if (first != std::string_view::npos)
        return exponent + static_cast<long long>(whole.size() - first) - 1 > 0;
    if (dot == std::string_view::npos) return false;  // zero
    const std::string_view fraction = mantissa.substr(dot + 1);
    const std::size_t nz = fraction.find_first_not_of('0');
    if (nz == std::string_view::npos) return false;  // zero
    return exponent - static_cast<long long>(nz) - 1 > 0;
}

// The offset of the first number in the text that is too large for a double, or npos. Called
// only after nlohmann refused one, so the text before it is valid JSON: strings are skipped
// by their quotes.
std::size_t first_overflowing_number(std::string_view text) {
    for (std::size_t i = 0; i < text.size();) {
        const char ch = text[i];
        if (ch == '"') {
            for (++i; i < text.size() && text[i] != '"'; ++i)
                if (text[i] == '\\') ++i;
            ++i;
        } else if (ch == '-' || (ch >= '0' && ch <= '9')) {
            const std::string_view token = number_token(text, i);
            double value = 0;
            const auto r = std::from_chars(token.data(), token.data() + token.size(), value);
            if (r.ec == std::errc::result_out_of_range && overflows(token)) return i;
            i += token.size();
        } else {
            ++i;
        }
    }
    return std::string_view::npos;
}

}  // namespace

// ---- Public API ----------------------------------------------------------------------------

std::string appearance_dims_disagree(Dims given, const std::string& file, Dims header) {
    auto text = [](Dims d) {
        std::string out = "[";  // appended: see in_quotes
        out += std::to_string(d.x);
        out += ", ";
        out += std::to_string(d.y);
        out += ", ";
        out += std::to_string(d.z);
        out += ']';
        return out;
    };
    return text(given) + " disagrees with " + in_quotes(file) + ", whose header says " +
           text(header) + " (an NRRD texture needs no dims)";
}

std::string SpecError::to_string() const {
    // One line, whatever a key or a message from elsewhere holds (the pointer itself keeps
    // RFC 6901's escapes only, so that it finds the key).
    return pointer.empty() ? printable(message) : printable(pointer) + ": " + printable(message);
}

void throw_spec_errors(const std::vector<SpecError>& errors, const std::string& context,
                       const std::string& note) {
    if (errors.empty()) return;
    std::string message;
    if (errors.size() > 1) message = std::to_string(errors.size()) + " errors:";
    for (const SpecError& e : errors) {
        if (!message.empty()) message += '\n';
        message += e.to_string();
    }
    if (!note.empty()) message += "\n" + note;
    throw Error(ErrorKind::InvalidArgument, context, message);
}

nlohmann::ordered_json parse_spec_text(const std::string& text, const std::string& source_name,
                                       std::vector<SpecError>* errors) {
    // Every failure is the client's (InvalidArgument), at a place in the text; nothing that
    // nlohmann throws gets past here, and no message holds a byte that is not UTF-8.
    const std::size_t bad_utf8 = first_invalid_utf8(text);
    auto not_utf8 = [&] {
        return Error(ErrorKind::InvalidArgument, place_in_text(source_name, text, bad_utf8),
                     "not UTF-8: " + printable(bad_sequence(text, bad_utf8)) +
                         " (a spec is JSON text, which must be UTF-8)");
    };
    try {
        Json j = Json::parse(text, DuplicateKeys(errors));
        if (bad_utf8 != std::string::npos) throw not_utf8();  // nlohmann accepts none; be sure
        return j;
    } catch (const Json::parse_error& e) {
        // e.byte counts from 1 and points at the character that failed (one past the end at
        // the end of input).
        const std::size_t i = e.byte == 0 ? 0 : std::min<std::size_t>(e.byte - 1, text.size());
        if (bad_utf8 <= i) throw not_utf8();
        throw Error(ErrorKind::InvalidArgument, place_in_text(source_name, text, i),
                    "JSON syntax error: " + printable(without_prefix(e.what())));
    } catch (const Json::out_of_range& e) {
        // 406: a number beyond a double (1e400). nlohmann gives no place; it is the first such
        // number, since everything before it parsed.
        const std::size_t at = first_overflowing_number(text);
        if (at != std::string::npos) {
            throw Error(ErrorKind::InvalidArgument, place_in_text(source_name, text, at),
                        "the number " + printable(prefix_of(number_token(text, at), 40)) +
                            " is too large (numbers must be finite: at most about 1.8e308)");
        }
        throw Error(ErrorKind::InvalidArgument, source_name,
                    "JSON error: " + printable(without_prefix(e.what())));
    } catch (const Json::exception& e) {
        throw Error(ErrorKind::InvalidArgument, source_name,
                    "JSON error: " + printable(without_prefix(e.what())));
    }
}

std::vector<SpecError> check_render_spec(const nlohmann::ordered_json& j, RenderSpec* out) {
    Checker c;
    RenderSpec spec;
    check_document(c, j, &spec);
    if (out) *out = std::move(spec);
    return std::move(c.errors);
}

std::vector<SpecError> check_render_spec(const nlohmann::json& j, RenderSpec* out) {
    return check_render_spec(Json(j), out);  // converted as it is: no dump, no re-parse
}

RenderSpec parse_render_spec(const std::string& json_text, const std::string& source_name) {
    std::vector<SpecError> errors;
    const Json j = parse_spec_text(json_text, source_name, &errors);
    RenderSpec spec;
    const auto more = check_render_spec(j, &spec);
    errors.insert(errors.end(), more.begin(), more.end());
    throw_spec_errors(errors, source_name);
    return spec;
}

std::string read_spec_file(const std::string& path) {
    // A spec that is not there, a folder or an oversized file is a bad argument (exit 2, 400);
    // one that exists but cannot be read stays an Io error.
    std::error_code ec;
    const fs::file_status status = fs::status(path, ec);
    if (status.type() == fs::file_type::not_found)
        throw Error(ErrorKind::InvalidArgument, path, "no such spec file");
    if (fs::is_directory(status))
        throw Error(ErrorKind::InvalidArgument, path, "is a folder, not a spec file");
    if (const std::uint64_t size = fs::file_size(path, ec); !ec && size > kMaxSpecBytes) {
        throw Error(ErrorKind::InvalidArgument, path,
                    "holds " + std::to_string(size) + " bytes; a spec is at most " +
                        std::to_string(kMaxSpecBytes) + " (16 MiB)");
    }
    const auto bytes = read_file_bytes(path, kMaxSpecBytes);
    return std::string(bytes.begin(), bytes.end());
}

RenderSpec read_render_spec(const std::string& path) {
    RenderSpec spec = parse_render_spec(read_spec_file(path), path);
    resolve_spec_paths(&spec, fs::path(path).parent_path().string());
    throw_spec_errors(resolve_field_series(&spec), path);
    return spec;
}

void resolve_spec_paths(RenderSpec* spec, const std::string& base_dir) {
    if (base_dir.empty()) return;
    auto fix = [&](std::string& p) {
        if (p.empty() || fs::path(p).is_absolute()) return;
        p = (fs::path(base_dir) / p).lexically_normal().string();
    };
    if (!is_builtin_name(spec->field.source)) fix(spec->field.source);
    SeriesSource& series = spec->field.series;
    if (series.kind == SeriesKind::Glob || series.kind == SeriesKind::Pvd) fix(series.pattern);
    for (std::string& f : series.files) fix(f);
    if (spec->lines.source == LinesSource::File) fix(spec->lines.file);
    for (ViewSpec& v : spec->views) fix(v.appearance.file);
}

nlohmann::ordered_json resolved_spec_json(const RenderSpec& spec) {
    Json j;
    j["version"] = spec.version;
    Json field;
    const SeriesSource& series = spec.field.series;
    const bool builtin = is_builtin_name(spec.field.source) && series.kind != SeriesKind::Glob &&
                         series.kind != SeriesKind::List && series.kind != SeriesKind::Pvd;
    if (series.kind == SeriesKind::Glob || series.kind == SeriesKind::Pvd) {
        field["series"] = series.pattern;
    } else if (series.kind == SeriesKind::List) {
        field["series"] = series.files;
    } else {
        field["source"] = spec.field.source;
    }
    if (!series.times.empty()) field["times"] = series.times;
    if (!builtin) field["array"] = spec.field.array;
    field["max_memory"] = spec.field.max_memory;
    const ResampleOptions& rs = spec.field.resample;
    if (builtin) {
        // sampled on their own grid: no resampling
    } else if (rs.dims.count() > 0) {
        field["resample"] = {{"dims", Json::array({rs.dims.x, rs.dims.y, rs.dims.z})}};
    } else {
        field["resample"] = {{"max_points", rs.max_points}};
    }
    j["field"] = field;
    j["lines"] = lines_json(spec.lines, spec.animation.animates_time());
    Json volumes = Json::object();
    if (spec_uses_coherence_volume(spec)) {
        volumes["coherence"] = spec.volumes.coherence == Dims{0, 0, 0} ? Json(0)
                               : spec.volumes.coherence_longest ? Json(spec.volumes.coherence.x)
                                                                : dims_json(spec.volumes.coherence);
    }
    if (spec_uses_trace_volume(spec)) {
        volumes["trace"] =
            spec.volumes.trace_longest ? Json(spec.volumes.trace.x) : dims_json(spec.volumes.trace);
    }
    j["volumes"] = volumes;
    Json views = Json::array();
    for (const ViewSpec& v : spec.views) views.push_back(view_json(v));
    j["views"] = views;
    const AnimationSpec& a = spec.animation;
    Json anim;
    // Under time "steps" (and a range cut at the steps) the frames follow from the series.
    const bool frames_follow =
        a.time == TimeMode::Steps || (a.time == TimeMode::Range && !a.frames_given);
    if (!frames_follow) anim["frames"] = a.frames;
    anim["l_offset_per_frame"] = a.l_offset_per_frame;
    anim["orbit_deg_per_frame"] = a.orbit_deg_per_frame;
    anim["orbit_axis"] = vec_json(a.orbit_axis);
    if (a.time == TimeMode::Steps) anim["time"] = "steps";
    if (a.time == TimeMode::Range) anim["time"] = {{"from", a.time_from}, {"to", a.time_to}};
    if (frames_follow) anim["frames_per_step"] = a.frames_per_step;
    j["animation"] = anim;
    const OutputSpec& o = spec.output;
    Json& out = j["output"] = Json::object();
    if (o.frames) {  // with frames false they have no effect (only the videos are kept)
        out["png"] = o.png;
        out["exr"] = o.exr;
    }
    out["width"] = o.width;
    out["height"] = o.height;
    out["lines_vtk"] = o.lines_vtk;
    out["coherence_vti"] = o.coherence_vti;
    out["trace_vti"] = o.trace_vti;
    if (o.video) {
        out["video"] = {{"format", std::string(to_string(o.video->format))},
                        {"fps", o.video->fps},
                        {"quality", o.video->quality}};
        out["frames"] = o.frames;
    }
    return j;
}

namespace {

void format_into(const Json& j, int indent, std::string* out) {
    const std::string pad(std::size_t(indent) + 2, ' ');
    if (j.is_object() && !j.empty()) {
        *out += "{\n";
        for (auto it = j.begin(); it != j.end(); ++it) {
            if (it != j.begin()) *out += ",\n";
            *out += pad;
            *out += json_text(Json(it.key()));
            *out += ": ";
            format_into(it.value(), indent + 2, out);
        }
        *out += '\n';
        *out += std::string(std::size_t(indent), ' ');
        *out += '}';
    } else if (j.is_array() && !j.empty() &&
               std::any_of(j.begin(), j.end(), [](const Json& e) { return e.is_structured(); })) {
        *out += "[\n";
        for (std::size_t i = 0; i < j.size(); ++i) {
            if (i > 0) *out += ",\n";
            *out += pad;
            format_into(j[i], indent + 2, out);
        }
        *out += '\n';
        *out += std::string(std::size_t(indent), ' ');
        *out += ']';
    } else if (j.is_array()) {
        *out += '[';
        for (std::size_t i = 0; i < j.size(); ++i) {
            if (i > 0) *out += ", ";
            *out += json_text(j[i]);
        }
        *out += ']';
    } else {
        *out += json_text(j);
    }
}

}  // namespace

std::string format_spec_json(const nlohmann::ordered_json& j) {
    std::string out;
    format_into(j, 0, &out);
    return out;
}

Dims aspect_dims(const Box& box, int longest) {
    const Vec3 size = box.size();
    const double most = std::max({size.x, size.y, size.z});
    Dims d{longest, longest, longest};
    if (!(most > 0)) return d;
    for (int a = 0; a < 3; ++a) {
        const long n = std::lround((longest - 1) * (size[a] / most)) + 1;
        (a == 0 ? d.x : a == 1 ? d.y : d.z) = int(std::clamp<long>(n, 2, longest));
    }
    return d;
}

namespace {

// The smallest spacing of `dims` points spanning the box corner to corner.
double smallest_spacing(const Box& box, Dims dims) {
    const Vec3 size = box.size();
    double h = kInf;
    for (int a = 0; a < 3; ++a)
        if (dims[a] > 1) h = std::min(h, size[a] / (dims[a] - 1));
    return std::isfinite(h) ? h : length(size);
}

}  // namespace

Framing view_framing(const RenderSpec& spec, const ViewSpec& vs) {
    Framing f;
    f.aspect = double(spec.output.width) / spec.output.height;
    f.fov_deg = vs.view.camera.fov_deg;
    f.orbit_frames = spec.animation.frames;
    f.orbit_step_deg = spec.animation.orbit_deg_per_frame;
    f.orbit_axis = spec.animation.orbit_axis;
    return f;
}

std::vector<SpecError> spec_warnings(const RenderSpec& spec, const Box* box) {
    std::vector<SpecError> warnings;
    for (std::size_t i = 0; i < spec.views.size(); ++i) {
        const RaycastView& v = spec.views[i].view;
        // A tube thinner than about a trace voxel has no voxel centre well inside it along much
        // of its length: trilinear d rises above T between them and the tube breaks into dots
        // and dashes (0.004 at 128^3 on the tornado; 0.012 at 64^3 a mottled fog).
        const Dims& trace = spec.volumes.trace;
        if (box && mode_draws_trace(v.mode) && spec.views[i].lengths_resolved &&
            !spec.volumes.trace_longest && trace.x > 1 && trace.y > 1 && trace.z > 1) {
            const double voxel = smallest_spacing(*box, trace);
            const double ratio = v.thickness / voxel;
            if (ratio < 1) {
                const int longest = std::max({trace.x, trace.y, trace.z});
                // The resolution at which the thickness is 1.25 voxels (the default).
                const double wanted = std::ceil((longest - 1) * 1.25 / ratio) + 1;
                char text[400];
                std::snprintf(text, sizeof text,
                              "%.4g is %.2f trace voxels (trace volume %d x %d x %d, voxel "
                              "%.4g): a tube thinner than about one voxel breaks up into dots "
                              "and dashes; give at least \"1 voxels\" (%.4g), or "
                              "\"volumes\": {\"trace\": %.0f} for this thickness at 1.25 voxels",
                              v.thickness, ratio, trace.x, trace.y, trace.z, voxel, voxel,
                              std::min(wanted, double(kMaxVolume)));
                warnings.push_back({"/views/" + std::to_string(i) + "/thickness", text});
            }
        }
        // Beyond a voxel the lattice of samples along neighbouring rays beats against the
        // tubes' edges (and the coherence volume's voxels): rope-like bands.
        if (v.mode != RenderMode::CoherenceSlice && v.step_voxels > 1) {
            warnings.push_back({"/views/" + std::to_string(i) + "/step_voxels",
                                num(v.step_voxels) +
                                    " voxels per ray step skips parts of each voxel: expect "
                                    "rope-like bands across the tubes; at most 1 (default "
                                    "0.5) samples every voxel"});
        }
    }
    // Particle paths: a frame on the side of the release its lines do not run to draws none.
    const LinesSpec& l = spec.lines;
    const std::vector<double>& ft = spec.animation.frame_times;
    if (l.source == LinesSource::Pathlines && l.release_time && !ft.empty()) {
        const double t0 = *l.release_time;
        const Direction d = l.integration.direction;
        const bool any = std::any_of(ft.begin(), ft.end(), [&](double t) {
            return t == t0 || (t > t0 && d != Direction::Backward) ||
                   (t < t0 && d != Direction::Forward);
        });
        if (!any)
            warnings.push_back({"/lines/release_time",
                                num(t0) + " is " + (d == Direction::Forward ? "after" : "before") +
                                    " every frame's time, and the pathlines run " +
                                    (d == Direction::Forward ? "forward" : "backward") +
                                    " from it: every frame is drawn without them"});
    }
    return warnings;
}

std::vector<SpecError> resolve_field_box(RenderSpec* spec, const Box& box, Dims field_dims) {
    Checker c;
    // Volumes given as one number: that is the longest axis, the others follow the box.
    VolumesSpec& vol = spec->volumes;
    if (vol.trace_longest) {
        vol.trace = aspect_dims(box, vol.trace.x);
        vol.trace_longest = false;
    }
    if (vol.coherence_longest) {
        vol.coherence = aspect_dims(box, vol.coherence.x);
        vol.coherence_longest = false;
    }
    const double diagonal = length(box.size());
    const double cell = smallest_spacing(box, field_dims);
    const double trace_voxel = smallest_spacing(box, vol.trace);
    const double coherence_voxel =
        vol.coherence.x > 0 ? smallest_spacing(box, vol.coherence) : cell;
    auto world = [&](Length* l, double voxel) {
        switch (l->unit) {
            case LengthUnit::Percent:
                l->value *= diagonal / 100;
                break;
            case LengthUnit::Voxels:
                l->value *= voxel;
                break;
            case LengthUnit::Cells:
                l->value *= cell;
                break;
            case LengthUnit::World:
                break;
        }
        l->unit = LengthUnit::World;
        return l->value;
    };
    // Lines: max_length 0 is ten box diagonals (as the tracer takes it), echoed as that.
    if (spec->lines.source != LinesSource::File) {
        Length& ml = spec->lines.max_length;
        double m = world(&ml, cell);
        if (m == 0) ml.value = m = 10 * diagonal;
        spec->lines.integration.max_length = m;
        spec->lines.seeding.integration.max_length = m;
    }
    const std::string box_text = vec_text(box.lo) + " to " + vec_text(box.hi);
    auto check_points = [&](const std::vector<Vec3>& points) {
        for (std::size_t i = 0; i < points.size(); ++i) {
            if (!box.contains(points[i])) {
                c.error("/lines/seeds/" + std::to_string(i),
                        vec_text(points[i]) + " is outside the field's box " + box_text);
            }
        }
    };
    if (spec->lines.source == LinesSource::Seeds || spec->lines.source == LinesSource::Pathlines)
        check_points(spec->lines.seeds);
    if (spec->lines.source == LinesSource::Automatic &&
        spec->lines.seeding.initial == InitialLines::Seeds) {
        check_points(spec->lines.seeding.seeds);
    }
    const double half_diagonal = 0.5 * length(box.size());
    for (std::size_t i = 0; i < spec->views.size(); ++i) {
        ViewSpec& vs = spec->views[i];
        RaycastView& v = vs.view;
        const std::string ptr = "/views/" + std::to_string(i);
        if (!vs.camera_given) {
            v.camera = default_camera(box, view_framing(*spec, vs));
            vs.camera_given = vs.camera_default = true;
        }
        if (!vs.lengths_resolved) {
            v.thickness = world(&vs.thickness, trace_voxel);
            v.fade = world(&vs.fade, trace_voxel);
            v.distance_scale = world(&vs.distance_scale, coherence_voxel);
            for (std::size_t p = 0; p < vs.clip_offsets.size() && p < v.clip_planes.size(); ++p) {
                ClipPlane& plane = v.clip_planes[p];
                if (vs.clip_offsets[p].unit != LengthUnit::World) {
                    // Measured from the box's centre: n.(p - centre) + offset >= 0.
                    const double rel = world(&vs.clip_offsets[p], trace_voxel);
                    vs.clip_offsets[p].value = rel - dot(normalize(plane.normal), box.center());
                }
                plane.offset = vs.clip_offsets[p].value;
            }
            vs.lengths_resolved = true;
            if (mode_draws_trace(v.mode) && v.fade > v.thickness) {
                c.error(ptr + "/fade", num(v.fade) + " is not in [0, " + num(v.thickness) +
                                           "] (at most thickness, in world units)");
            }
        }
        if (mode_draws_trace(v.mode) && v.thickness > half_diagonal) {
            c.error(ptr + "/thickness", num(v.thickness) + " is not in (0, " + num(half_diagonal) +
                                            "] (half the diagonal of the field's box)");
        }
        if (v.mode == RenderMode::CoherenceSlice) {
            const int a = std::clamp(v.slice_axis, 0, 2);
            if (!vs.slice_position_given) {
                v.slice_position = box.center()[a];
                vs.slice_position_given = true;
            } else if (vs.slice_position_percent >= 0) {
                const double t = vs.slice_position_percent / 100;
                v.slice_position = t == 1 ? box.hi[a] : box.lo[a] + t * (box.hi[a] - box.lo[a]);
                vs.slice_position_percent = -1;
            } else if (!(v.slice_position >= box.lo[a] && v.slice_position <= box.hi[a])) {
                c.error(ptr + "/slice/position",
                        num(v.slice_position) + " is not in [" + num(box.lo[a]) + ", " +
                            num(box.hi[a]) + "] (the field's box along " + kAxisNames[a] + ")");
            }
        }
    }
    return std::move(c.errors);
}

std::vector<SpecError> check_spec_files(const RenderSpec& spec) {
    Checker c;
    auto exists = [&](const std::string& ptr, const std::string& path) {
        std::error_code ec;
        if (fs::is_regular_file(path, ec)) return true;
        c.error(ptr, "no such file: " + in_quotes(path));
        return false;
    };
    // A series' files are found (and checked) by resolve_field_series.
    if (!spec.field.is_series() && !is_builtin_name(spec.field.source))
        exists("/field/source", spec.field.source);
    if (spec.lines.source == LinesSource::File) exists("/lines/file", spec.lines.file);
    for (std::size_t i = 0; i < spec.views.size(); ++i) {
        const AppearanceSpec& a = spec.views[i].appearance;
        if (a.file.empty() || !mode_draws_trace(spec.views[i].view.mode)) continue;
        const std::string ptr = "/views/" + std::to_string(i) + "/appearance/file";
        if (!exists(ptr, a.file)) continue;
        if (is_nrrd_appearance(a.file)) {
            try {
                const Dims d = read_appearance_nrrd_dims(a.file);
                if (a.file_dims != Dims{0, 0, 0} && a.file_dims != d) {
                    c.error("/views/" + std::to_string(i) + "/appearance/dims",
                            appearance_dims_disagree(a.file_dims, a.file, d));
                }
            } catch (const Error& e) {
                c.error(ptr, e.what());
            }
            continue;
        }
        std::error_code ec;
        const std::uint64_t size = fs::file_size(a.file, ec);
        const std::uint64_t need = std::uint64_t(a.file_dims.count()) * 4;
        if (!ec && size != need) {
            c.error(ptr, in_quotes(a.file) + " holds " + std::to_string(size) + " bytes; " +
                             std::to_string(a.file_dims.x) + " x " + std::to_string(a.file_dims.y) +
                             " x " + std::to_string(a.file_dims.z) + " RGBA8 texels need " +
                             std::to_string(need));
        }
    }
    return std::move(c.errors);
}

// Views draw only when frames are written.
static bool spec_draws_frames(const RenderSpec& spec) {
    return spec.output.png || spec.output.exr || spec.output.video.has_value();
}

bool spec_uses_coherence_volume(const RenderSpec& spec) {
    if (lines_seed_automatically(spec.lines) || spec.output.coherence_vti) return true;
    return spec_draws_frames(spec) &&
           std::any_of(spec.views.begin(), spec.views.end(),
                       [](const ViewSpec& v) { return mode_needs_coherence(v.view.mode); });
}

bool spec_uses_trace_volume(const RenderSpec& spec) {
    if (spec.output.trace_vti) return true;
    return spec_draws_frames(spec) &&
           std::any_of(spec.views.begin(), spec.views.end(),
                       [](const ViewSpec& v) { return mode_draws_trace(v.view.mode); });
}

std::string_view to_string(LinesSource source) {
    switch (source) {
        case LinesSource::Automatic:
            return "automatic";
        case LinesSource::Seeds:
            return "seeds";
        case LinesSource::File:
            return "file";
        case LinesSource::Pathlines:
            return "pathlines";
    }
    return "?";
}

std::string_view to_string(RenderMode mode) {
    switch (mode) {
        case RenderMode::Trace:
            return "trace";
        case RenderMode::CoherenceSlice:
            return "coherence_slice";
        case RenderMode::CoherenceVolume:
            return "coherence_volume";
        case RenderMode::Blend:
            return "blend";
    }
    return "?";
}

std::string_view to_string(InitialLines initial) {
    switch (initial) {
        case InitialLines::Centre:
            return "centre";
        case InitialLines::Seeds:
            return "seeds";
        case InitialLines::None:
            return "none";
    }
    return "?";
}

}  // namespace tracevol
