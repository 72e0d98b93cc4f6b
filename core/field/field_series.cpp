#include "core/field/field_series.h"

#include <fnmatch.h>

#include <algorithm>
#include <cctype>
#include <charconv>
#include <cmath>
#include <filesystem>
#include <functional>
#include <limits>
#include <optional>
#include <string_view>

#include "core/field/builtin/analytic_field.h"
#include "core/field/load_field.h"
#include "core/field/readers/field_reader.h"
#include "core/field/readers/vtk_xml.h"
#include "core/io/file_bytes.h"
#include "core/util/error.h"
#include "core/util/parallel.h"

namespace tracevol {

namespace {

namespace fs = std::filesystem;

// A .pvd names its datasets; it holds no data, so a few MiB is plenty.
constexpr std::uint64_t kMaxPvdBytes = std::uint64_t(16) << 20;

std::string num(double v) {
    if (v == std::floor(v) && std::fabs(v) < 1e15) return std::to_string(static_cast<long long>(v));
    char buf[32];
    const auto r = std::to_chars(buf, buf + sizeof buf, v);
    return std::string(buf, r.ptr);
}

std::string vec_text(const Vec3& v) {
    std::string out = "(";  // appended: GCC 12 warns falsely (-Wrestrict) on "(" + ...
    out += num(v.x);
    out += ", ";
    out += num(v.y);
    out += ", ";
    out += num(v.z);
    out += ')';
    return out;
}

std::string dims_text(Dims d) {
    return std::to_string(d.x) + " x " + std::to_string(d.y) + " x " + std::to_string(d.z);
}

bool has_wildcard(std::string_view s) { return s.find_first_of("*?[") != std::string_view::npos; }

const std::string kConfineRule =
    "; a series on the server names the files uploaded with the job, by their plain names";

}  // namespace

bool natural_less(const std::string& a, const std::string& b) {
    std::size_t i = 0, j = 0;
    const auto digit = [](char c) { return c >= '0' && c <= '9'; };
    while (i < a.size() && j < b.size()) {
        if (digit(a[i]) && digit(b[j])) {
            std::size_t ie = i, je = j;
            while (ie < a.size() && digit(a[ie])) ++ie;
            while (je < b.size() && digit(b[je])) ++je;
            // The numbers without their leading zeros: the longer is larger, else by digits.
            std::size_t is = i, js = j;
            while (is + 1 < ie && a[is] == '0') ++is;
            while (js + 1 < je && b[js] == '0') ++js;
            const std::string_view na(a.data() + is, ie - is), nb(b.data() + js, je - js);
            if (na.size() != nb.size()) return na.size() < nb.size();
            if (na != nb) return na < nb;
            if (ie - i != je - j) return ie - i < je - j;  // "7" before "007"
            i = ie;
            j = je;
            continue;
        }
        if (a[i] != b[j])
            return static_cast<unsigned char>(a[i]) < static_cast<unsigned char>(b[j]);
        ++i;
        ++j;
    }
    return a.size() - i < b.size() - j;
}

std::vector<std::string> expand_series_glob(const std::string& pattern) {
    const fs::path p(pattern);
    const std::string name = p.filename().string();
    const fs::path folder = p.parent_path();
    if (has_wildcard(folder.string())) {
        throw Error(ErrorKind::InvalidArgument, pattern,
                    "wildcards may appear only in the file name, not in its folders");
    }
    std::vector<std::string> names;
    std::error_code ec;
    const fs::path dir = folder.empty() ? fs::path(".") : folder;
    for (const auto& e : fs::directory_iterator(dir, ec)) {
        const std::string n = e.path().filename().string();
        if (fnmatch(name.c_str(), n.c_str(), FNM_PERIOD) != 0) continue;
        std::error_code ec2;
        if (!e.is_regular_file(ec2)) continue;  // folders, sockets, dangling links
        names.push_back(n);
    }
    if (ec) {
        throw Error(ErrorKind::InvalidArgument, pattern,
                    "cannot list the folder '" + dir.string() + "' (" + ec.message() + ")");
    }
    if (names.empty()) throw Error(ErrorKind::InvalidArgument, pattern, "matches no file");
    std::sort(names.begin(), names.end(), natural_less);
    std::vector<std::string> files;
    for (const std::string& n : names) files.push_back((folder / n).string());
    return files;
}

std::vector<SeriesStep> read_pvd(const std::string& path) {
    using namespace vtk_xml;
    const std::string text =
        read_summary_text(path, kMaxPvdBytes, "a .pvd collection", "its datasets");
    XmlScanner xs(text, true, path);
    XmlTag t;
    struct Named {
        double time;
        std::string name;
        std::uint64_t offset;
    };
    std::vector<Named> named;
    bool root = false, collection = false;
    int depth = 0;
    while (xs.next(&t)) {
        if (t.kind == XmlTag::Kind::End) {
            if (--depth == 0) break;
            continue;
        }
        if (!root) {
            const XmlAttr* ty = vtk_file_type(path, t);
            if (!ty || ty->value != "Collection") {
                throw Error(ErrorKind::Format, at_byte(path, ty ? ty->offset : t.offset),
                            "VTKFile type is '" + (ty ? ty->value : std::string()) +
                                "'; a .pvd holds a Collection");
            }
            root = true;
        } else if (t.name == "Collection" && depth == 1) {
            collection = true;
        } else if (t.name == "DataSet" && depth == 2 && collection) {
            const XmlAttr* ts = t.find("timestep");
            const XmlAttr* f = t.find("file");
            if (!f || f->value.empty()) {
                throw Error(ErrorKind::Format, at_byte(path, t.offset),
                            "<DataSet> has no file attribute naming its dataset");
            }
            double time = 0;
            if (!ts || !parse_double(trim(ts->value), &time) || !std::isfinite(time)) {
                throw Error(ErrorKind::Format, at_byte(path, ts ? ts->offset : t.offset),
                            ts ? "timestep '" + shown(ts->value) + "' is not a finite number"
                               : std::string("<DataSet> has no timestep attribute"));
            }
            named.push_back({time, f->value, f->offset});
        }
        if (t.kind == XmlTag::Kind::Start) ++depth;
        if (t.kind == XmlTag::Kind::Empty && depth == 0) break;
    }
    if (!root) throw Error(ErrorKind::Format, path, "no <VTKFile> element");
    if (named.empty()) throw Error(ErrorKind::Format, path, "the collection names no dataset");
    std::stable_sort(named.begin(), named.end(),
                     [](const Named& a, const Named& b) { return a.time < b.time; });
    for (std::size_t i = 1; i < named.size(); ++i) {
        if (named[i].time == named[i - 1].time) {
            throw Error(ErrorKind::Format, at_byte(path, named[i].offset),
                        "'" + named[i].name + "' and '" + named[i - 1].name +
                            "' are both at timestep " + num(named[i].time) +
                            ": a step of several parts is not read (merge the parts into one "
                            "dataset, e.g. ParaView's Merge Blocks, then Resample To Image)");
        }
    }
    // Every name is checked before any dataset is read.
    std::vector<SeriesStep> steps;
    for (const Named& n : named)
        steps.push_back({resolve_named_file(path, n.name, n.offset, "dataset"), n.time});
    return steps;
}

const char* to_string(SeriesTimes t) {
    switch (t) {
        case SeriesTimes::Given:
            return "given";
        case SeriesTimes::Pvd:
            return "pvd";
        case SeriesTimes::TimeValue:
            return "time_value";
        case SeriesTimes::Index:
            return "index";
    }
    return "?";
}

const char* describe(SeriesTimes t) {
    switch (t) {
        case SeriesTimes::Given:
            return "given (times)";
        case SeriesTimes::Pvd:
            return "the .pvd's timestep attributes";
        case SeriesTimes::TimeValue:
            return "each file's TimeValue (FieldData)";
        case SeriesTimes::Index:
            return "none in the files: 0, 1, 2, ... in order";
    }
    return "?";
}

namespace {

bool is_vtk_xml_dataset(const std::string& path) {
    std::string ext = fs::path(path).extension().string();
    std::transform(ext.begin(), ext.end(), ext.begin(),
                   [](unsigned char c) { return char(std::tolower(c)); });
    return ext == ".vti" || ext == ".vtr" || ext == ".vts" || ext == ".vtu";
}

// The files' own times (TimeValue), where every step has one: the steps sorted by them. False
// when none has one. `shown(i)` is step i's name as the messages give it.
bool take_time_values(std::vector<SeriesStep>* steps,
                      const std::function<std::string(std::size_t)>& shown) {
    std::vector<std::optional<double>> t(steps->size());
    std::optional<std::size_t> with, without;
    for (std::size_t i = 0; i < steps->size(); ++i) {
        const std::string& file = (*steps)[i].source;
        if (is_vtk_xml_dataset(file)) t[i] = read_vtk_xml_time_value(file);
        if (t[i] && !with) with = i;
        if (!t[i] && !without) without = i;
    }
    if (!with) return false;
    if (without) {
        throw Error(ErrorKind::InvalidArgument, (*steps)[*without].source,
                    "has no TimeValue, while " + shown(*with) + " gives its time as one (" +
                        num(*t[*with]) +
                        "): give every step a TimeValue, or none, or give the series' times");
    }
    std::vector<std::size_t> order(steps->size());
    for (std::size_t i = 0; i < order.size(); ++i) order[i] = i;
    std::stable_sort(order.begin(), order.end(),
                     [&](std::size_t a, std::size_t b) { return *t[a] < *t[b]; });
    std::vector<SeriesStep> sorted;
    for (std::size_t k = 0; k < order.size(); ++k) {
        const std::size_t i = order[k];
        if (k > 0 && *t[i] == *t[order[k - 1]]) {
            throw Error(ErrorKind::InvalidArgument, (*steps)[i].source,
                        "has TimeValue " + num(*t[i]) + ", as " + shown(order[k - 1]) +
                            " has: two steps at one time (give the series' times)");
        }
        sorted.push_back({(*steps)[i].source, *t[i]});
    }
    *steps = std::move(sorted);
    return true;
}

}  // namespace

std::vector<SeriesStep> find_series_steps(const SeriesSource& s, const std::string& confine_to,
                                          SeriesTimes* times_from) {
    SeriesTimes from_dummy;
    SeriesTimes& from = times_from ? *times_from : from_dummy;
    from = s.times.empty() ? SeriesTimes::Index : SeriesTimes::Given;
    const bool confined = !confine_to.empty();
    // A name the series gives, as the reader opens it: inside confine_to when confined.
    auto located = [&](const std::string& name, const std::string& context) {
        if (confined) return resolve_in_folder(confine_to, name, context, "file", kConfineRule);
        std::error_code ec;
        if (!fs::is_regular_file(name, ec))
            throw Error(ErrorKind::InvalidArgument, context, "no such file: '" + name + "'");
        return name;
    };
    std::vector<SeriesStep> steps;
    switch (s.kind) {
        case SeriesKind::None:
            throw Error(ErrorKind::InvalidArgument, "series", "not a series");
        case SeriesKind::List:
            if (s.files.empty()) throw Error(ErrorKind::InvalidArgument, "series", "names no file");
            for (std::size_t i = 0; i < s.files.size(); ++i)
                steps.push_back(
                    {located(s.files[i], "series step " + std::to_string(i)), double(i)});
            break;
        case SeriesKind::Glob: {
            std::string pattern = s.pattern;
            if (confined) {
                const fs::path p(s.pattern);
                if (p.is_absolute() || s.pattern.find_first_of("/\\") != std::string::npos)
                    throw Error(ErrorKind::InvalidArgument, s.pattern,
                                "a series on the server is a pattern of the uploaded files' "
                                "names, without folders");
                pattern = (fs::path(confine_to) / p).string();
            }
            const std::vector<std::string> files = expand_series_glob(pattern);
            for (std::size_t i = 0; i < files.size(); ++i) {
                const std::string shown =
                    confined ? fs::path(files[i]).filename().string() : files[i];
                steps.push_back({confined ? located(shown, s.pattern) : files[i], double(i)});
            }
            break;
        }
        case SeriesKind::Pvd:
            steps = read_pvd(located(s.pattern, s.pattern));
            if (!s.times.empty()) {
                throw Error(ErrorKind::InvalidArgument, s.pattern,
                            "a .pvd gives its steps' times (timestep); times is for files that "
                            "carry none");
            }
            from = SeriesTimes::Pvd;
            return steps;
        case SeriesKind::Builtin: {
            const BuiltinSpec b = parse_builtin_spec(s.pattern);
            const std::vector<std::string> timed = builtin_fields_with_param("t");
            if (std::find(timed.begin(), timed.end(), b.name) == timed.end()) {
                std::string list;
                for (const std::string& n : timed) list += (list.empty() ? "" : ", ") + n;
                throw Error(ErrorKind::InvalidArgument, s.pattern,
                            "builtin:" + b.name +
                                " has no time parameter t; a builtin series "
                                "varies t of: " +
                                list);
            }
            if (b.params.count("t")) {
                throw Error(ErrorKind::InvalidArgument, s.pattern,
                            "sets t, which the series' times give each step");
            }
            if (s.times.empty()) {
                throw Error(ErrorKind::InvalidArgument, s.pattern,
                            "a builtin series needs times: the values of t of its steps");
            }
            for (double t : s.times) steps.push_back({s.pattern + ":t=" + num(t), t});
            break;
        }
    }
    if (s.times.empty() && s.kind != SeriesKind::Builtin) {
        const auto shown = [&](std::size_t i) {
            std::string name = "'";  // appended: GCC 12 warns falsely (-Wrestrict) on "'" + ...
            name += confined ? fs::path(steps[i].source).filename().string() : steps[i].source;
            name += '\'';
            return name;
        };
        if (take_time_values(&steps, shown)) from = SeriesTimes::TimeValue;
    }
    if (!s.times.empty()) {
        if (s.times.size() != steps.size()) {
            throw Error(ErrorKind::InvalidArgument, "times",
                        std::to_string(s.times.size()) + " times for " +
                            std::to_string(steps.size()) + " steps: give one time per step");
        }
        for (std::size_t i = 0; i < steps.size(); ++i) steps[i].time = s.times[i];
    }
    for (std::size_t i = 1; i < steps.size(); ++i) {
        if (!(steps[i].time > steps[i - 1].time)) {
            throw Error(ErrorKind::InvalidArgument, "times",
                        "times[" + std::to_string(i) + "] = " + num(steps[i].time) +
                            " is not after times[" + std::to_string(i - 1) +
                            "] = " + num(steps[i - 1].time) + ": the steps' times must increase");
        }
    }
    return steps;
}

std::string describe_series(const std::vector<SeriesStep>& steps) {
    if (steps.empty()) return "no steps";
    if (steps.size() == 1) return "1 step, at time " + num(steps[0].time);
    return std::to_string(steps.size()) + " steps, times " + num(steps.front().time) + " to " +
           num(steps.back().time);
}

// --- FieldSeries ---------------------------------------------------------------------------

FieldSeries::FieldSeries(std::vector<SeriesStep> steps, const ReadOptions& options, int threads,
                         const StageControl& control,
                         const std::function<void(std::size_t)>& progress)
    : steps_(std::move(steps)), options_(options), threads_(threads) {
    if (steps_.empty()) throw Error(ErrorKind::InvalidArgument, "series", "has no steps");
    for (std::size_t i = 1; i < steps_.size(); ++i) {
        if (!(steps_[i].time > steps_[i - 1].time))
            throw Error(ErrorKind::InvalidArgument, steps_[i].source,
                        "the series' times must increase");
    }
    info_.resize(steps_.size());
    for (std::size_t i = 0; i < steps_.size(); ++i) {
        control.throw_if_cancelled("field");
        // At most two held, the one being read included: the slot of step i - 2 goes first.
        held_[i % 2].reset();
        VectorField f = read(i);
        if (i == 0) {
            dims_ = f.dims();
            origin_ = f.origin();
            spacing_ = f.spacing();
            step_bytes_ = f.memory_bytes();
        } else {
            // What differs, as this step has it and as the first step has it.
            std::string mine, first;
            if (!(f.dims() == dims_)) {
                mine = dims_text(f.dims()) + " points";
                first = dims_text(dims_) + " points";
            }
            for (int a = 0; a < 3 && mine.empty(); ++a) {
                const double tol = 1e-6 * spacing_[a];
                if (std::fabs(f.origin()[a] - origin_[a]) > tol) {
                    mine = "origin " + vec_text(f.origin());
                    first = "origin " + vec_text(origin_);
                } else if (std::fabs(f.spacing()[a] - spacing_[a]) > tol) {
                    mine = "spacing " + vec_text(f.spacing());
                    first = "spacing " + vec_text(spacing_);
                }
            }
            if (!mine.empty()) {
                throw Error(ErrorKind::Format, steps_[i].source,
                            "step " + std::to_string(i) + " (time " + num(steps_[i].time) +
                                ") has " + mine + " where the first step (" + steps_[0].source +
                                ") has " + first +
                                ": every step of a series shares one grid (resample the steps "
                                "onto one, e.g. ParaView's Resample To Image with the same "
                                "bounds and dimensions)");
            }
        }
        info_[i].stats = f.stats();
        info_[i].notes = f.notes();
        max_speed_ = std::max(max_speed_, f.stats().max_speed);
        held_[i % 2] = Held{i, std::move(f)};
        if (progress) progress(i);
    }
}

VectorField FieldSeries::read(std::size_t i) {
    ++reads_;
    VectorField f = load_field(steps_[i].source, options_, threads_);
    if (local_) f.move_to_local_frame();
    return f;
}

Vec3 FieldSeries::move_to_local_frame() {
    const Vec3 corner = origin_;
    origin_ = {0, 0, 0};
    local_ = true;
    for (auto& h : held_)
        if (h) h->field.move_to_local_frame();
    return corner;
}

const VectorField* FieldSeries::held(std::size_t i) const {
    for (const auto& h : held_)
        if (h && h->index == i) return &h->field;
    return nullptr;
}

const VectorField& FieldSeries::step(std::size_t i, std::optional<std::size_t> keep) {
    if (i >= steps_.size())
        throw Error(ErrorKind::InvalidArgument, "series",
                    "step " + std::to_string(i) + " of " + std::to_string(steps_.size()));
    if (const VectorField* f = held(i)) return *f;
    // The slot to refill: an empty one, else the one `keep` does not need.
    std::size_t slot = !held_[0] ? 0 : !held_[1] ? 1 : (keep && held_[0]->index == *keep) ? 1 : 0;
    if (window_ && held_[slot] &&
        (held_[slot]->index == window_->lo || held_[slot]->index == window_->hi))
        window_.reset();
    held_[slot].reset();  // dropped before the read: never three steps at once
    VectorField f = read(i);
    if (!(f.dims() == dims_))
        throw Error(ErrorKind::Format, steps_[i].source,
                    "changed since the series was opened: its grid is now " + dims_text(f.dims()) +
                        " points, not " + dims_text(dims_));
    held_[slot] = Held{i, std::move(f)};
    return held_[slot]->field;
}

StepInterval FieldSeries::interval_at(double t) const {
    const TimeRange r = time_range();
    if (!r.contains(t))
        throw Error(
            ErrorKind::InvalidArgument, "time",
            num(t) + " is outside the series' times [" + num(r.begin) + ", " + num(r.end) + "]");
    if (steps_.size() == 1) return {0, 0, 0};
    // The last step at or before t, but never the last step itself (its interval ends there).
    const auto it = std::upper_bound(steps_.begin(), steps_.end(), t,
                                     [](double v, const SeriesStep& s) { return v < s.time; });
    std::size_t lo = std::size_t(it - steps_.begin()) - 1;
    lo = std::min(lo, steps_.size() - 2);
    const double t0 = steps_[lo].time, t1 = steps_[lo + 1].time;
    return {lo, lo + 1, std::clamp((t - t0) / (t1 - t0), 0.0, 1.0)};
}

VectorField FieldSeries::field_at(double t) {
    const StepInterval iv = interval_at(t);
    step(iv.lo, iv.hi);
    const VectorField& b = step(iv.hi, iv.lo);
    const VectorField& a = *held(iv.lo);
    if (iv.weight == 0 || iv.lo == iv.hi) return a;
    if (iv.weight == 1) return b;
    // (1 - w) a + w b per component, in double, rounded once: the same bytes on any thread
    // count; NaN (an invalid sample in either step) stays NaN.
    const double w = iv.weight;
    const std::vector<float>& da = a.data();
    const std::vector<float>& db = b.data();
    std::vector<float> out(da.size());
    parallel_for(
        da.size(), threads_,
        [&](std::size_t begin, std::size_t end) {
            for (std::size_t k = begin; k < end; ++k)
                out[k] = float((1 - w) * double(da[k]) + w * double(db[k]));
        },
        std::size_t(1) << 16);
    VectorField f(a.dims(), a.origin(), a.spacing(), std::move(out));
    for (const std::string& n : a.notes()) f.add_note(n);
    return f;
}

TimeSampleStatus FieldSeries::sample(const Vec3& p, double t, Vec3* v) const {
    if (!time_range().contains(t)) return TimeSampleStatus::OutOfTime;
    if (!window_) return TimeSampleStatus::NotLoaded;
    const double t0 = steps_[window_->lo].time, t1 = steps_[window_->hi].time;
    if (t < t0 || t > t1) return TimeSampleStatus::NotLoaded;
    const VectorField* a = held(window_->lo);
    const VectorField* b = held(window_->hi);
    Vec3 va, vb;
    const SampleStatus sa = a->sample(p, &va);
    if (sa == SampleStatus::OutOfDomain) return TimeSampleStatus::OutOfDomain;
    if (sa == SampleStatus::Invalid) return TimeSampleStatus::Invalid;
    if (window_->lo == window_->hi) {
        *v = va;
        return TimeSampleStatus::Ok;
    }
    const SampleStatus sb = b->sample(p, &vb);
    if (sb != SampleStatus::Ok) return TimeSampleStatus::Invalid;  // same grid: not out of it
    const double w = (t - t0) / (t1 - t0);
    *v = va * (1 - w) + vb * w;
    return TimeSampleStatus::Ok;
}

TimeRange FieldSeries::time_range() const { return {steps_.front().time, steps_.back().time}; }

Box FieldSeries::bounds() const {
    // As VectorField::bounds computes it, to the bit.
    return {origin_,
            {origin_.x + (dims_.x - 1) * spacing_.x, origin_.y + (dims_.y - 1) * spacing_.y,
             origin_.z + (dims_.z - 1) * spacing_.z}};
}

std::vector<double> FieldSeries::time_knots() const {
    std::vector<double> t;
    for (const SeriesStep& s : steps_) t.push_back(s.time);
    return t;
}

TimeRange FieldSeries::loaded_range() const {
    if (!window_) {
        constexpr double inf = std::numeric_limits<double>::infinity();
        return {inf, -inf};  // holds no time
    }
    return {steps_[window_->lo].time, steps_[window_->hi].time};
}

TimeRange FieldSeries::load(double t) {
    if (!time_range().contains(t)) return loaded_range();
    StepInterval iv = interval_at(t);
    iv.weight = 0;
    step(iv.lo, iv.hi);
    step(iv.hi, iv.lo);
    window_ = iv;
    return loaded_range();
}

}  // namespace tracevol
