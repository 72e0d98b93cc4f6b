// A time series of fields on one grid: the steps a glob, a list of files, a ParaView .pvd
// collection or a builtin field at several times name (find_series_steps), and FieldSeries,
// which reads them when needed, holds at most the two steps around a time, and gives the field
// at any time between them, linear in time (also as a TimeSampler, for pathlines). Depends on
// load_field.h (every reader's format may be a step) and time_sampler.h.
#pragma once

#include <array>
#include <cstddef>
#include <functional>
#include <optional>
#include <string>
#include <vector>

#include "core/field/readers/field_reader.h"
#include "core/field/time_sampler.h"
#include "core/field/vector_field.h"
#include "core/util/stage_control.h"

namespace tracevol {

// One step: a field file (any format read_field_file reads) or a builtin name with its time
// parameter set ("builtin:tornado:64:t=5"), and its time.
struct SeriesStep {
    std::string source;
    double time = 0;
    bool operator==(const SeriesStep&) const = default;
};

// How a series is named (the spec's field.series, `tracevol info`'s arguments).
enum class SeriesKind {
    None,     // not a series
    Glob,     // pattern: "data/flow_*.vti" (wildcards * ? [...] in the file name only)
    List,     // files, in time order
    Pvd,      // pattern: a ParaView collection, its <DataSet timestep=... file=...>
    Builtin,  // pattern: a builtin name with a time parameter, at `times`
};

struct SeriesSource {
    SeriesKind kind = SeriesKind::None;
    std::string pattern;             // Glob, Pvd, Builtin
    std::vector<std::string> files;  // List
    std::vector<double> times;       // given times; empty: the .pvd's, else 0, 1, 2, ...
    bool operator==(const SeriesSource&) const = default;
};

// Names in natural order: runs of digits compare as numbers ("flow_2" before "flow_10"),
// the rest byte by byte; equal numbers with more leading zeros sort after.
bool natural_less(const std::string& a, const std::string& b);

// The regular files a glob matches, in natural order of their names. Wildcards (* ? [...],
// fnmatch rules; a leading '.' only matched by a pattern that starts with one) may appear in
// the last component only. Throws InvalidArgument (context: the pattern) when none matches.
std::vector<std::string> expand_series_glob(const std::string& pattern);

// A .pvd's datasets, sorted by time (as ParaView sorts them). Each file must lie in the .pvd's
// folder or below it (resolve_named_file); a dataset without a timestep or a file, two at the
// same time (parts of one step are not read: merge them), or none at all are errors naming the
// byte.
std::vector<SeriesStep> read_pvd(const std::string& path);

// Where a series' times came from.
enum class SeriesTimes {
    Given,      // SeriesSource::times (the spec's field.times, `info --times`)
    Pvd,        // the .pvd's timestep attributes
    TimeValue,  // each file's TimeValue field data (VTK XML, as ParaView writes a series)
    Index,      // none: 0, 1, 2, ... in order
};
// "given", "pvd", "time_value", "index"; and in words ("each file's TimeValue", ...).
const char* to_string(SeriesTimes t);
const char* describe(SeriesTimes t);

// The steps of a series, in ascending time. Times come from `times` (as many as steps,
// strictly ascending), else from the .pvd, else, for a glob or a list, from each file's
// TimeValue (read_vtk_xml_time_value) where every step has one (the steps then sorted by it,
// as ParaView's file series are; some steps with one and some without is an error naming the
// first without, two at one time an error naming both), else 0, 1, 2, ...; a builtin series
// needs times and a field with a parameter t that its name does not set. With `confine_to`
// non-empty every file (the list's, the glob's matches, the .pvd and its datasets) must lie
// inside that folder (relative names only, no '..', no link out): the server's rule for a job's
// uploads. Errors name the file or the index. *times_from, when given, says where the times
// came from.
std::vector<SeriesStep> find_series_steps(const SeriesSource& source,
                                          const std::string& confine_to = "",
                                          SeriesTimes* times_from = nullptr);

// The two steps around a time t: t = (1 - weight) * t_lo + weight * t_hi; lo == hi for a
// single step. At a step's time the weight is 0 (that step is lo), at the last step's 1.
struct StepInterval {
    std::size_t lo = 0, hi = 0;
    double weight = 0;
};

// What the scan learned of one step.
struct SeriesStepInfo {
    FieldStats stats;
    std::vector<std::string> notes;  // what the reader did (VectorField::notes)
};

class FieldSeries final : public TimeSampler {
public:
    // Reads every step once, in order, holding at most two (the last two stay held): each
    // must share the first step's grid (dims, origin and spacing within 1e-6 of a cell), else
    // Error(Format, that step) saying what differs; the steps' speed ranges give max_speed().
    // `steps` must be in ascending time (find_series_steps gives them so). Stops with
    // Error(Cancelled) between steps when control's flag is set; `progress(i)` after step i.
    FieldSeries(std::vector<SeriesStep> steps, const ReadOptions& options, int threads = 0,
                const StageControl& control = {},
                const std::function<void(std::size_t)>& progress = {});

    const std::vector<SeriesStep>& steps() const { return steps_; }
    std::size_t size() const { return steps_.size(); }
    const SeriesStepInfo& info(std::size_t i) const { return info_[i]; }
    Dims dims() const { return dims_; }
    Vec3 origin() const { return origin_; }
    Vec3 spacing() const { return spacing_; }
    // Bytes one step holds (samples and mask, as VectorField::memory_bytes).
    std::size_t step_bytes() const { return step_bytes_; }
    // How many times a step was read (the scan's included): reads happen only when needed.
    std::size_t reads() const { return reads_; }

    // The steps around t; throws InvalidArgument when t is outside time_range().
    StepInterval interval_at(double t) const;
    // Step i, read unless it is held; reading drops the held step not needed by `keep`.
    const VectorField& step(std::size_t i, std::optional<std::size_t> keep = std::nullopt);
    // The field at time t, linear in time between the two steps around it (a copy of the step
    // at a step's time). NaN where either step is invalid. Notes and grid are the first step's.
    VectorField field_at(double t);

    // Moves the grid's corner to (0, 0, 0), as VectorField::move_to_local_frame, for the steps
    // held and every step read later; returns where it was (world = local + the result).
    // sample(), bounds() and field_at() then answer in that frame (pathlines in the lines').
    Vec3 move_to_local_frame();

    // TimeSampler
    TimeSampleStatus sample(const Vec3& p, double t, Vec3* v) const override;
    TimeRange time_range() const override;
    Box bounds() const override;
    Vec3 cell_size() const override { return spacing_; }
    double max_speed() const override { return max_speed_; }
    std::vector<double> time_knots() const override;
    TimeRange loaded_range() const override;
    TimeRange load(double t) override;

private:
    struct Held {
        std::size_t index = 0;
        VectorField field;
    };
    const VectorField* held(std::size_t i) const;
    VectorField read(std::size_t i);

    std::vector<SeriesStep> steps_;
    std::vector<SeriesStepInfo> info_;
    ReadOptions options_;
    int threads_ = 0;
    Dims dims_;
    Vec3 origin_, spacing_{1, 1, 1};
    std::size_t step_bytes_ = 0;
    double max_speed_ = 0;
    std::size_t reads_ = 0;
    std::array<std::optional<Held>, 2> held_;
    // The interval sample() answers, set by load(): steps window_.lo and window_.hi held.
    std::optional<StepInterval> window_;
    bool local_ = false;  // steps are read into the local frame (move_to_local_frame)
};

// "3 steps, times 0 to 10" and the like, for notes.
std::string describe_series(const std::vector<SeriesStep>& steps);

}  // namespace tracevol
