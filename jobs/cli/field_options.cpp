#include "jobs/cli/field_options.h"

#include <cmath>

#include "core/util/error.h"

namespace tracevol::cli {

std::vector<OptionSpec> field_option_specs() {
    return {
        {"threads", true, false, "N  worker threads (default: all cores)"},
        {"max-memory", true, false,
         "BYTES  refuse fields needing more (default 8G; K/M/G suffixes)"},
        {"array", true, false, "NAME  which vector array to load from a file with several"},
        {"resample", true, false,
         "NXxNYxNZ  grid a .vts/.vtu (curvilinear, unstructured) field is resampled onto"},
        {"resample-max-points", true, false,
         "N  most points of the automatic resample grid (default 16777216)"},
        {"raw-dims", true, false, "NXxNYxNZ  read the file as headerless raw with these dims"},
        {"raw-type", true, false, "TYPE  raw sample type: float32 (default) or float64"},
        {"raw-big-endian", false, false, "raw data is big-endian"},
        {"raw-header", true, false, "BYTES  bytes to skip before raw data"},
        {"raw-origin", true, false, "X,Y,Z  origin of a raw grid (default 0,0,0)"},
        {"raw-spacing", true, false, "X,Y,Z  spacing of a raw grid (default 1,1,1)"},
    };
}

std::uint64_t parse_bytes(const std::string& text, const std::string& context) {
    std::string digits = text;
    double scale = 1;
    if (!digits.empty()) {
        const char s = static_cast<char>(std::toupper(static_cast<unsigned char>(digits.back())));
        if (s == 'K' || s == 'M' || s == 'G' || s == 'T') {
            scale = s == 'K'   ? 1024.0
                    : s == 'M' ? 1048576.0
                    : s == 'G' ? 1073741824.0
                               : 1099511627776.0;
            digits.pop_back();
        }
    }
    const auto bad = [&] {
        return Error(ErrorKind::InvalidArgument, context,
                     "'" + text + "' is not a byte count (an integer, or with K, M, G or T: 512M)");
    };
    if (digits.empty()) throw bad();
    double v = 0;
    try {
        v = parse_number(digits, context) * scale;
    } catch (const Error&) {
        throw bad();  // "nan", "inf", "1e400": the message says what a byte count is
    }
    if (!(v >= 0 && v <= 1.8e19)) throw bad();  // written so that NaN fails too
    return static_cast<std::uint64_t>(v);
}

// "NXxNYxNZ" (or "X"), each a whole number in [1, 1 << 30]. Not sscanf's %d, which overflows
// silently on "99999999999".
static Dims parse_dims(const std::string& text, const std::string& context) {
    int d[3] = {0, 0, 0};
    std::size_t start = 0;
    for (int a = 0; a < 3; ++a) {
        const std::size_t x = a < 2 ? text.find_first_of("xX", start) : text.size();
        const auto n = x == std::string::npos
                           ? std::nullopt
                           : parse_integer(std::string_view(text).substr(start, x - start));
        if (!n || !(*n >= 1 && *n <= (1 << 30))) {
            throw Error(ErrorKind::InvalidArgument, context,
                        "'" + text + "' is not NXxNYxNZ with sizes in [1, 1073741824]");
        }
        d[a] = static_cast<int>(*n);
        start = x + 1;
    }
    return {d[0], d[1], d[2]};
}

ReadOptions read_options_from(const Args& args) {
    ReadOptions r;
    if (auto m = args.str("max-memory")) r.memory_limit = parse_bytes(*m, "--max-memory");
    r.array_name = args.str_or("array", "");
    r.resample.threads = threads_from(args);
    if (auto d = args.str("resample")) r.resample.dims = parse_dims(*d, "--resample");
    if (auto n = args.str("resample-max-points")) {
        const auto v = parse_integer(*n);
        if (!v || *v < 8) {
            throw Error(ErrorKind::InvalidArgument, "--resample-max-points",
                        "'" + *n + "' is not a whole number of at least 8");
        }
        r.resample.max_points = std::uint64_t(*v);
    }
    if (args.has("resample") && args.has("resample-max-points")) {
        throw Error(ErrorKind::InvalidArgument, "--resample-max-points",
                    "give --resample (a fixed grid) or --resample-max-points, not both");
    }
    const bool any_raw = args.has("raw-type") || args.has("raw-big-endian") ||
                         args.has("raw-header") || args.has("raw-origin") ||
                         args.has("raw-spacing");
    if (args.has("raw-dims")) {
        RawLayout raw;
        raw.dims = parse_dims(*args.str("raw-dims"), "--raw-dims");
        const std::string type = args.str_or("raw-type", "float32");
        if (type == "float32")
            raw.type = ScalarType::Float32;
        else if (type == "float64")
            raw.type = ScalarType::Float64;
        else
            throw Error(ErrorKind::InvalidArgument, "--raw-type",
                        "'" + type + "' is not float32 or float64");
        raw.big_endian = args.flag("raw-big-endian");
        if (auto h = args.str("raw-header")) raw.header_bytes = parse_bytes(*h, "--raw-header");
        if (auto o = args.str("raw-origin")) raw.origin = parse_vec3(*o, "--raw-origin");
        if (auto s = args.str("raw-spacing")) raw.spacing = parse_vec3(*s, "--raw-spacing");
        r.raw = raw;
    } else if (any_raw) {
        throw Error(ErrorKind::InvalidArgument, "--raw-dims", "raw layout options need --raw-dims");
    }
    return r;
}

int threads_from(const Args& args) { return args.int_or("threads", 0, 0, 1024); }

}  // namespace tracevol::cli
