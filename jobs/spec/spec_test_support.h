// Test support for the spec tests: check a spec's text as the CLI does (parse, then every
// rule), and print its errors. Header-only, for jobs/spec/*_test.cpp.
#pragma once

#include <string>
#include <vector>

#include "jobs/spec/spec_json.h"

namespace tracevol::spec_test {

// The errors of `text` (parse errors, then the spec's rules); the checked spec in *out.
inline std::vector<SpecError> check(const std::string& text, RenderSpec* out = nullptr) {
    std::vector<SpecError> errors;
    const nlohmann::ordered_json j = parse_spec_text(text, "test.json", &errors);
    RenderSpec spec;
    const auto more = check_render_spec(j, &spec);
    errors.insert(errors.end(), more.begin(), more.end());
    if (out) *out = spec;
    return errors;
}

// One "pointer: message" line per error.
inline std::string joined(const std::vector<SpecError>& errors) {
    std::string s;
    for (const auto& e : errors) s += e.to_string() + "\n";
    return s;
}

}  // namespace tracevol::spec_test
