// tracevol validate: check a render spec (docs/spec.md) without running it and print the
// resolved spec, every default filled, on stdout. All errors go to stderr at once (exit 2).
#include <cstdio>
#include <filesystem>
#include <iostream>
#include <nlohmann/json.hpp>
#include <optional>

#include "core/field/load_field.h"
#include "core/io/file_bytes.h"
#include "core/util/error.h"
#include "jobs/cli/args.h"
#include "jobs/cli/commands.h"
#include "jobs/spec/spec_json.h"

namespace tracevol::cli {

namespace {

std::vector<OptionSpec> validate_specs() {
    return {
        {"field", true, false,
         "FIELD  check with this field instead of the spec's (relative to the working folder)"},
        {"load-field", false, false,
         "read a field file (under /field/max_memory) to check what needs its box"},
        {"help", false, false, "show this help"},
    };
}

}  // namespace

int cmd_validate(const std::vector<std::string>& argv) {
    const auto specs = validate_specs();
    const Args args(argv, specs);
    if (args.flag("help")) {
        std::cout
            << "usage: tracevol validate SPEC.json [--field FIELD] [--load-field]\n\n"
               "Checks a render spec without running it and prints the resolved spec (every\n"
               "default filled) on stdout. Files the spec names must exist; a builtin field\n"
               "also gives its box, so default cameras, slice positions, seeds and thickness\n"
               "are checked against it. Field files are not read unless --load-field.\n\n"
            << format_options(specs);
        return 0;
    }
    if (args.positional().size() != 1) {
        throw Error(ErrorKind::InvalidArgument, "validate",
                    "expects one spec file (got " + std::to_string(args.positional().size()) + ")");
    }
    const std::string path = args.positional()[0];
    const auto bytes = read_file_bytes(path, std::uint64_t(16) << 20);

    std::vector<SpecError> errors;
    nlohmann::ordered_json j =
        parse_spec_text(std::string(bytes.begin(), bytes.end()), path, &errors);
    const std::optional<std::string> field = args.str("field");
    if (field && j.is_object()) {
        // Checked like the spec's own field; errors name /field/source.
        if (j.contains("field") && j["field"].is_object())
            j["field"]["source"] = *field;
        else
            j["field"] = *field;
    }
    RenderSpec spec;
    const auto found = check_render_spec(j, &spec);
    errors.insert(errors.end(), found.begin(), found.end());

    std::string field_note;
    if (errors.empty()) {
        resolve_spec_paths(&spec, std::filesystem::path(path).parent_path().string());
        if (field) spec.field.source = *field;  // relative to the working folder, as typed
        const auto missing = check_spec_files(spec);
        errors.insert(errors.end(), missing.begin(), missing.end());
        std::optional<Box> box;
        if (is_builtin_name(spec.field.source)) {
            box = load_analytic_field(spec.field.source)->bounds();
            field_note = "builtin field: checked against its box";
        } else if (args.flag("load-field") && missing.empty()) {
            try {
                ReadOptions read;
                read.memory_limit = spec.field.max_memory;
                read.array_name = spec.field.array;
                box = load_field(spec.field.source, read).bounds();
                field_note = "field file read: checked against its box";
            } catch (const Error& e) {
                errors.push_back({"/field/source", e.what()});
            }
        } else {
            field_note = "field file found, not read; --load-field reads it and checks its box";
        }
        if (box) {
            const auto outside = resolve_field_box(&spec, *box);
            errors.insert(errors.end(), outside.begin(), outside.end());
        }
    }
    throw_spec_errors(errors, path);
    std::cout << format_spec_json(resolved_spec_json(spec)) << "\n";
    std::fprintf(stderr, "tracevol validate: %s is valid (%s)\n", path.c_str(), field_note.c_str());
    return 0;
}

}  // namespace tracevol::cli
