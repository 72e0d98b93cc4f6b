// tracevol validate: check a render spec (docs/spec.md) without running it and print the
// resolved spec, every default filled, on stdout. All errors go to stderr at once (exit 2):
// those of the document, of the files it names and of the field's box and the memory
// estimate, each later check run on whatever the earlier ones found well-formed.
#include <cstdio>
#include <filesystem>
#include <iostream>
#include <nlohmann/json.hpp>
#include <optional>

#include "core/field/builtin/analytic_field.h"
#include "core/field/load_field.h"
#include "core/util/error.h"
#include "jobs/cli/args.h"
#include "jobs/cli/commands.h"
#include "jobs/cli/field_options.h"
#include "jobs/pipeline/pipeline.h"
#include "jobs/spec/spec_json.h"

namespace tracevol::cli {

namespace {

std::vector<OptionSpec> validate_specs() {
    return {
        {"field", true, false,
         "FIELD  check with this field instead of the spec's (relative to the working folder)"},
        {"load-field", false, false,
         "read a field file (under /field/max_memory) to check what needs its box"},
        {"threads", true, false, "N  threads for --load-field (default: all cores)"},
        {"max-memory", true, false,
         "BYTES  refuse specs estimated above this, as render does (default 8G; K/M/G/T)"},
        {"help", false, false, "show this help"},
    };
}

// Whether one pointer is the other or lies under it ("" is above every pointer).
bool related(const std::string& a, const std::string& b) {
    const std::string& shorter = a.size() <= b.size() ? a : b;
    const std::string& longer = a.size() <= b.size() ? b : a;
    return longer.compare(0, shorter.size(), shorter) == 0 &&
           (longer.size() == shorter.size() || longer[shorter.size()] == '/');
}

// What a later check's error at `ptr` was computed from: an earlier error there makes it
// noise. Seeds are checked by index, and a bad seed is left out of the list, so any seed
// error voids them all; an appearance file is checked against its dims.
std::string depends_on(const std::string& ptr) {
    if (related(ptr, "/lines/seeds")) return "/lines/seeds";
    if (ptr.rfind("/views/", 0) == 0) {
        if (const auto a = ptr.find("/appearance"); a != std::string::npos)
            return ptr.substr(0, a + std::string("/appearance").size());
    }
    return ptr;
}

class Rounds {
public:
    const std::vector<SpecError>& errors() const { return errors_; }
    bool clean_under(const std::string& ptr) const {
        for (const SpecError& e : errors_)
            if (related(e.pointer, ptr)) return false;
        return true;
    }
    void add(const std::vector<SpecError>& found) {
        errors_.insert(errors_.end(), found.begin(), found.end());
    }
    // A later round's errors, less those that follow from an earlier round's.
    void add_later(const std::vector<SpecError>& found) {
        const std::size_t earlier = errors_.size();
        for (const SpecError& e : found) {
            bool noise = false;
            for (std::size_t i = 0; i < earlier && !noise; ++i)
                noise = related(errors_[i].pointer, depends_on(e.pointer));
            if (!noise) errors_.push_back(e);
        }
    }

private:
    std::vector<SpecError> errors_;
};

}  // namespace

int cmd_validate(const std::vector<std::string>& argv) {
    const auto specs = validate_specs();
    const Args args(argv, specs);
    if (args.flag("help")) {
        std::cout
            << "usage: tracevol validate SPEC.json [--field FIELD] [--load-field] [options]\n\n"
               "Checks a render spec without running it and prints the resolved spec (every\n"
               "default filled) on stdout. Every error is reported at once: the document's,\n"
               "then the files it names (they must exist), then what needs the field's box\n"
               "(default cameras, slice positions, seeds, thickness) and the memory estimate\n"
               "render refuses above --max-memory. A builtin field gives its box; a field\n"
               "file is read only with --load-field. A check that cannot run because of an\n"
               "earlier error says so. A valid spec's memory estimate goes to stderr.\n\n"
            << format_options(specs);
        return 0;
    }
    if (args.positional().size() != 1) {
        throw Error(ErrorKind::InvalidArgument, "validate",
                    "expects one spec file (got " + std::to_string(args.positional().size()) + ")");
    }
    const std::string path = args.positional()[0];
    const int threads = threads_from(args);
    const std::uint64_t memory_limit = args.has("max-memory")
                                           ? parse_bytes(*args.str("max-memory"), "--max-memory")
                                           : PipelineOptions{}.memory_limit;

    // 1. The document (a syntax error ends it here: nothing else can be read).
    Rounds rounds;
    std::vector<SpecError> duplicates;
    nlohmann::ordered_json j = parse_spec_text(read_spec_file(path), path, &duplicates);
    rounds.add(duplicates);
    const std::optional<std::string> field = args.str("field");
    if (field && j.is_object()) {
        // Checked like the spec's own field; errors name /field/source.
        if (j.contains("field") && j["field"].is_object())
            j["field"]["source"] = *field;
        else
            j["field"] = *field;
    }
    RenderSpec spec;
    rounds.add(check_render_spec(j, &spec));

    // 2. Files, for the paths that parsed.
    resolve_spec_paths(&spec, std::filesystem::path(path).parent_path().string());
    if (field) spec.field.source = *field;  // relative to the working folder, as typed
    rounds.add_later(check_spec_files(spec));
    // A series: its steps found (a glob, a .pvd), its times and the frames' times checked.
    if (rounds.clean_under("/field")) rounds.add_later(resolve_field_series(&spec));

    // 3. The field's box and size, once the field is known.
    std::optional<Box> box;
    std::optional<Dims> dims;
    std::string field_note, skipped;
    if (!rounds.clean_under("/field")) {
        skipped = "the field's box and the memory estimate (the field has errors)";
    } else if (is_builtin_name(spec.field.source)) {
        const auto analytic = load_analytic_field(spec.field.source);
        box = analytic->bounds();
        const BuiltinSpec b = parse_builtin_spec(spec.field.source);
        const int n = analytic->default_resolution();
        dims = b.dims.x > 0 ? b.dims : Dims{n, n, n};
        field_note = "builtin field: checked against its box";
    } else if (args.flag("load-field")) {
        try {
            ReadOptions read;
            read.memory_limit = spec.field.max_memory;
            read.array_name = spec.field.array;
            read.resample = spec.field.resample;
            const VectorField f = load_field(spec.field.source, read, threads);
            box = f.bounds();
            dims = f.dims();
            field_note = "field file read: checked against its box";
        } catch (const Error& e) {
            rounds.add({{"/field/source", e.what()}});
            skipped = "the field's box and the memory estimate (the field could not be read)";
        }
    } else {
        field_note = "field file found, not read; --load-field reads it and checks its box";
    }
    if (box) rounds.add_later(resolve_field_box(&spec, *box, *dims));
    std::optional<MemoryEstimate> estimate;
    if (dims && box && rounds.errors().empty()) {
        const MemoryEstimate& need = estimate.emplace(estimate_memory(spec, *dims, *box));
        if (need.peak() > memory_limit) {
            rounds.add(
                {{"", "the spec needs about " + need.describe() + ", more than --max-memory (" +
                          std::to_string(memory_limit >> 20) + " MiB)"}});
        }
    } else if (dims && skipped.empty()) {
        skipped = "the memory estimate (it needs the errors above fixed)";
    }
    throw_spec_errors(rounds.errors(), path, skipped.empty() ? "" : "not checked: " + skipped);
    std::cout << format_spec_json(resolved_spec_json(spec)) << "\n";
    for (const SpecError& w : spec_warnings(spec, box ? &*box : nullptr))
        std::fprintf(stderr, "tracevol validate: warning: %s\n", w.to_string().c_str());
    std::fprintf(stderr, "tracevol validate: %s is valid (%s)\n", path.c_str(), field_note.c_str());
    // What render would check against --max-memory, for sizing --max-memory, --job-memory or a
    // cluster job's memory (docs/spec.md, "Memory").
    if (estimate)
        std::fprintf(stderr,
                     "tracevol validate: memory estimate: %s, under --max-memory (%s MiB)\n",
                     estimate->describe().c_str(), std::to_string(memory_limit >> 20).c_str());
    return 0;
}

}  // namespace tracevol::cli
