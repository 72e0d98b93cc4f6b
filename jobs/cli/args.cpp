#include "jobs/cli/args.h"

#include <charconv>
#include <cmath>
#include <cstdio>
#include <sstream>

#include "core/util/error.h"

namespace tracevol::cli {

Args::Args(const std::vector<std::string>& args, const std::vector<OptionSpec>& specs) {
    for (std::size_t i = 0; i < args.size(); ++i) {
        const std::string& a = args[i];
        if (a.size() < 3 || a.compare(0, 2, "--") != 0) {
            if (a.size() > 1 && a[0] == '-' && !std::isdigit(static_cast<unsigned char>(a[1])) &&
                a[1] != '.') {
                throw Error(ErrorKind::InvalidArgument, a,
                            "unknown option (options start with --)");
            }
            positional_.push_back(a);
            continue;
        }
        std::string name = a.substr(2), value;
        bool inline_value = false;
        if (const auto eq = name.find('='); eq != std::string::npos) {
            value = name.substr(eq + 1);
            name = name.substr(0, eq);
            inline_value = true;
        }
        const OptionSpec* spec = nullptr;
        for (const auto& s : specs)
            if (s.name == name) spec = &s;
        if (!spec) throw Error(ErrorKind::InvalidArgument, "--" + name, "unknown option");
        if (spec->takes_value && !inline_value) {
            if (i + 1 >= args.size()) {
                throw Error(ErrorKind::InvalidArgument, "--" + name, "expects a value");
            }
            value = args[++i];
        }
        if (!spec->takes_value && inline_value) {
            throw Error(ErrorKind::InvalidArgument, "--" + name, "takes no value");
        }
        auto& slot = values_[name];
        if (!slot.empty() && !spec->repeatable) {
            throw Error(ErrorKind::InvalidArgument, "--" + name, "given more than once");
        }
        slot.push_back(value);
    }
}

std::vector<std::string> Args::all(const std::string& name) const {
    const auto it = values_.find(name);
    return it == values_.end() ? std::vector<std::string>{} : it->second;
}

std::optional<std::string> Args::str(const std::string& name) const {
    const auto it = values_.find(name);
    if (it == values_.end()) return std::nullopt;
    return it->second.front();
}

std::string Args::str_or(const std::string& name, const std::string& fallback) const {
    return str(name).value_or(fallback);
}

double parse_number(const std::string& text, const std::string& context) {
    // from_chars, not strtod: no locale, no leading blanks, no hex; "nan", "inf" and numbers
    // beyond a double (1e400) are refused here, so no caller's range check ever sees them.
    std::string_view t = text;
    if (t.size() > 1 && t[0] == '+' && t[1] != '-') t.remove_prefix(1);
    double v = 0;
    const auto [end, ec] = std::from_chars(t.data(), t.data() + t.size(), v);
    if (t.empty() || ec != std::errc() || end != t.data() + t.size() || !std::isfinite(v)) {
        throw Error(ErrorKind::InvalidArgument, context, "'" + text + "' is not a finite number");
    }
    return v;
}

std::optional<long long> parse_integer(std::string_view text) {
    if (text.size() > 1 && text[0] == '+' && text[1] != '-') text.remove_prefix(1);
    long long v = 0;
    const auto [end, ec] = std::from_chars(text.data(), text.data() + text.size(), v);
    if (text.empty() || ec != std::errc() || end != text.data() + text.size()) return std::nullopt;
    return v;
}

double Args::number_or(const std::string& name, double fallback) const {
    const auto s = str(name);
    return s ? parse_number(*s, "--" + name) : fallback;
}

double Args::positive_or(const std::string& name, double fallback) const {
    const double v = number_or(name, fallback);
    if (!(v > 0)) throw Error(ErrorKind::InvalidArgument, "--" + name, "must be > 0");
    return v;
}

double Args::number_in(const std::string& name, double fallback, double lo, double hi) const {
    const double v = number_or(name, fallback);
    if (!(v >= lo && v <= hi)) {
        throw Error(
            ErrorKind::InvalidArgument, "--" + name,
            format_number(v) + " is not in [" + format_number(lo) + ", " + format_number(hi) + "]");
    }
    return v;
}

int Args::int_or(const std::string& name, int fallback, int lo, int hi) const {
    const auto s = str(name);
    if (!s) return fallback;
    const double v = parse_number(*s, "--" + name);
    if (!(v >= lo && v <= hi) || v != std::floor(v)) {
        throw Error(ErrorKind::InvalidArgument, "--" + name,
                    "'" + *s + "' is not an integer in [" + std::to_string(lo) + ", " +
                        std::to_string(hi) + "]");
    }
    return static_cast<int>(v);
}

Vec3 parse_vec3(const std::string& text, const std::string& context) {
    std::string t = text;
    for (char& c : t)
        if (c == ',') c = ' ';
    std::istringstream in(t);
    std::string part;
    std::vector<double> v;
    while (in >> part) v.push_back(parse_number(part, context));
    if (v.size() != 3) {
        throw Error(ErrorKind::InvalidArgument, context, "'" + text + "' is not x,y,z");
    }
    return {v[0], v[1], v[2]};
}

std::string Args::required(const std::string& name) const {
    const auto v = str(name);
    if (!v) throw Error(ErrorKind::InvalidArgument, "--" + name, "is required");
    return *v;
}

void Args::expect_no_positional() const {
    if (!positional_.empty()) {
        throw Error(ErrorKind::InvalidArgument, positional_[0], "unexpected argument");
    }
}

std::string format_number(double value) {
    char b[32];
    std::snprintf(b, sizeof b, "%g", value);
    return b;
}

std::string format_options(const std::vector<OptionSpec>& specs) {
    std::string out;
    for (const auto& s : specs) {
        // Help text is "META  description" for options that take a value.
        std::string left = "  --";
        left += s.name;
        const auto sp = s.help.find("  ");
        if (s.takes_value && sp != std::string::npos) {
            left += ' ';
            left.append(s.help, 0, sp);
        }
        const std::string text = sp != std::string::npos ? s.help.substr(sp + 2) : s.help;
        if (left.size() < 30)
            left.resize(30, ' ');
        else
            left += "  ";
        out += left + text + "\n";
    }
    return out;
}

}  // namespace tracevol::cli
