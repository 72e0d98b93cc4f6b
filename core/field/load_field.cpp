#include "core/field/load_field.h"

namespace tracevol {

VectorField load_field(const std::string& name, const ReadOptions& options, int threads) {
    if (is_builtin_name(name)) {
        const BuiltinSpec spec = parse_builtin_spec(name);
        const auto field = make_analytic_field(spec.name, spec.params);
        const int n = field->default_resolution();
        const Dims dims = spec.dims.count() > 0 ? spec.dims : Dims{n, n, n};
        checked_product(name, options.memory_limit,
                        {std::uint64_t(dims.x), std::uint64_t(dims.y), std::uint64_t(dims.z), 3,
                         sizeof(float)});
        return field->sample_grid(dims, threads);
    }
    return read_field_file(name, options);
}

std::unique_ptr<AnalyticField> load_analytic_field(const std::string& name) {
    if (!is_builtin_name(name)) return nullptr;
    const BuiltinSpec spec = parse_builtin_spec(name);
    return make_analytic_field(spec.name, spec.params);
}

}  // namespace tracevol
