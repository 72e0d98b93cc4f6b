// Built-in analytic vector fields (tornado, abc, hill, spiral, burgers, lorenz and extreme test
// fields), each exactly evaluable at any point and sampleable onto a grid of any resolution.
// Fields with a closed-form flow map (spiral, burgers) expose it for accuracy tests and the
// work-precision benchmark. Depends on core/field.
#pragma once

#include <map>
#include <memory>
#include <mutex>
#include <string>
#include <string_view>
#include <vector>

#include "core/field/field_sampler.h"
#include "core/field/vector_field.h"

namespace tracevol {

class AnalyticField : public FieldSampler {
public:
    // The exact field at p (p may be anywhere; the value may be non-finite at a singularity).
    virtual Vec3 evaluate(const Vec3& p) const = 0;
    virtual std::string_view name() const = 0;

    // True if flow_map() is available.
    virtual bool has_flow_map() const { return false; }
    // Position at time t of the particle that is at `seed` at time 0, solving dx/dt = v(x)
    // exactly (closed form). Throws Error(Unsupported) where there is none.
    virtual Vec3 flow_map(const Vec3& seed, double t) const;

    // FieldSampler: sample() is evaluate() inside bounds(), OutOfDomain outside, Invalid where
    // the value is not finite.
    SampleStatus sample(const Vec3& p, Vec3* v) const override;
    Box bounds() const override { return box_; }
    // The cell of the default grid (default_resolution() points per axis).
    Vec3 cell_size() const override;
    // Estimated on a dense lattice on the first call (a process that never asks, `tracevol
    // info` among them, does not pay for it); thread-safe.
    double max_speed() const override;

    int default_resolution() const { return default_resolution_; }

    // The field sampled at dims points per axis spanning bounds() (x fastest), NaN/Inf kept
    // so the grid's validity mask marks them. Multithreaded over z slices.
    VectorField sample_grid(Dims dims, int threads = 0) const;

protected:
    AnalyticField(Box box, int default_resolution);
    // Call at the end of a subclass constructor: max_speed() is then estimated on a dense
    // lattice when first asked for (0 without this call).
    void init_max_speed() { speed_lattice_ = true; }
    // Fine finite-difference step for the exact field's curl: 1e-5 of the box.
    Vec3 curl_step() const override;

private:
    double lattice_max_speed() const;

    Box box_;
    int default_resolution_;
    bool speed_lattice_ = false;
    mutable std::once_flag speed_once_;
    mutable double max_speed_ = 0;
};

// A parsed "builtin:NAME[:N | :NXxNYxNZ][:key=value...]" field name.
struct BuiltinSpec {
    std::string name;
    Dims dims;  // {0,0,0} = the field's default resolution
    std::map<std::string, double> params;
};

// True for names starting with "builtin:".
bool is_builtin_name(std::string_view text);
// Parses a builtin field name; throws Error(InvalidArgument) naming the bad part.
BuiltinSpec parse_builtin_spec(std::string_view text);

// Names of the builtin fields, sorted.
std::vector<std::string> builtin_field_names();
// Those that take the parameter `param` ("t": the fields a builtin series varies in time).
std::vector<std::string> builtin_fields_with_param(std::string_view param);
// One-line description of each parameter a field takes, for --help and error messages.
std::string builtin_field_help();

// The analytic field `name` with parameters (unknown names or parameters are errors that list
// the known ones).
std::unique_ptr<AnalyticField> make_analytic_field(const std::string& name,
                                                   const std::map<std::string, double>& params);

// Convenience: parse and sample onto the grid ("builtin:tornado:64").
VectorField make_builtin_grid(std::string_view text, int threads = 0);

}  // namespace tracevol
