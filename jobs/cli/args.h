// A small command-line parser for the subcommands: --name value, --name=value, repeated
// options and flags, positional arguments. Unknown options are errors naming the option, and
// every value is checked where it is converted, so a typo never passes silently.
#pragma once

#include <map>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "core/math/vec3.h"

namespace tracevol::cli {

struct OptionSpec {
    std::string name;  // without the leading dashes
    bool takes_value = true;
    bool repeatable = false;
    std::string help;  // "VALUE  what it does"
};

class Args {
public:
    // Parses `args` against the known options; throws Error(InvalidArgument, "--name").
    Args(const std::vector<std::string>& args, const std::vector<OptionSpec>& specs);

    bool has(const std::string& name) const { return values_.count(name) > 0; }
    bool flag(const std::string& name) const { return has(name); }
    const std::vector<std::string>& positional() const { return positional_; }
    std::vector<std::string> all(const std::string& name) const;

    std::optional<std::string> str(const std::string& name) const;
    std::string str_or(const std::string& name, const std::string& fallback) const;
    // Numbers are finite (parse_number); ranges are checked so that nothing slips through.
    double number_or(const std::string& name, double fallback) const;
    double number_in(const std::string& name, double fallback, double lo, double hi) const;
    int int_or(const std::string& name, int fallback, int lo, int hi) const;
    double positive_or(const std::string& name, double fallback) const;
    // The value of a required option; throws Error(InvalidArgument, "--name", "is required").
    std::string required(const std::string& name) const;
    // Throws Error(InvalidArgument) naming the first positional argument, if there is one.
    void expect_no_positional() const;

private:
    std::map<std::string, std::vector<std::string>> values_;
    std::vector<std::string> positional_;
};

// "x,y,z" (or "x y z") to a Vec3; throws Error(InvalidArgument, context).
Vec3 parse_vec3(const std::string& text, const std::string& context);
// A finite number ("0.5", "+2", "1e-3"; not "nan", "inf", "1e400", " 5" or "0x10"); throws
// Error(InvalidArgument, context) naming the text.
double parse_number(const std::string& text, const std::string& context);
// A whole decimal integer that fits a long long, the whole text; nullopt otherwise.
std::optional<long long> parse_integer(std::string_view text);

// "%g" of a default value, for help texts.
std::string format_number(double value);

// Usage text: one line per option.
std::string format_options(const std::vector<OptionSpec>& specs);

}  // namespace tracevol::cli
