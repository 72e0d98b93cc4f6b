#include "core/io/vtk_polydata_writer.h"

#include <algorithm>
#include <climits>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <ostream>
#include <type_traits>

#include "core/io/atomic_file.h"
#include "core/util/error.h"

namespace tracevol {

namespace {

// Writes values as ASCII (nine per line) or big-endian binary.
class ArrayWriter {
public:
    ArrayWriter(std::ostream& out, bool binary) : out_(out), binary_(binary) {}

    template <typename T>
    void put(T value) {
        if (binary_) {
            unsigned char b[sizeof(T)];
            std::memcpy(b, &value, sizeof(T));
            for (std::size_t i = 0; i < sizeof(T); ++i)
                out_.put(static_cast<char>(b[sizeof(T) - 1 - i]));
            return;
        }
        if (count_ > 0) out_ << ((count_ % 9) == 0 ? '\n' : ' ');
        if constexpr (std::is_floating_point_v<T>) {
            char buf[32];
            std::snprintf(buf, sizeof buf, sizeof(T) == 8 ? "%.17g" : "%.9g", double(value));
            out_ << buf;
        } else {
            out_ << static_cast<long long>(value);
        }
        ++count_;
    }
    void put3(const Vec3& v) {
        put(float(v.x));
        put(float(v.y));
        put(float(v.z));
    }
    void put3_double(const Vec3& v) {
        put(v.x);
        put(v.y);
        put(v.z);
    }
    void end() {
        out_ << '\n';
        count_ = 0;
    }

private:
    std::ostream& out_;
    bool binary_;
    std::size_t count_ = 0;
};

Vec3 tangent_of(const StreamlinePoint& p) { return normalize(p.velocity); }

}  // namespace

void write_streamlines_vtk(const std::string& path, const std::vector<Streamline>& lines,
                           const PolydataWriteOptions& options) {
    std::size_t npoints = 0, ncells = 0;
    bool pathlines = false;  // then a time array too
    for (const auto& l : lines) {
        npoints += l.points.size();
        ncells += l.points.empty() ? 0 : 1;
        pathlines |= l.is_pathline();
    }
    // Legacy VTK connectivity is int32.
    if (npoints + ncells > std::uint64_t(INT32_MAX)) {
        throw Error(
            ErrorKind::LimitExceeded, path,
            std::to_string(npoints) + " points are more than VTK legacy POLYDATA can index");
    }
    write_file_atomically(path, [&](std::ostream& out) {
        ArrayWriter w(out, options.binary);
        out << "# vtk DataFile Version 4.2\n";
        out << (pathlines ? "tracevol pathlines" : "tracevol streamlines")
            << "; termination codes: 0 seed 1 out_of_domain 2 critical_point 3 loop 4 max_steps "
               "5 max_length 6 invalid_value 7 step_underflow 8 out_of_time 9 max_time\n";
        out << (options.binary ? "BINARY\n" : "ASCII\n");
        out << "DATASET POLYDATA\n";
        // float32 keeps 7 digits of a coordinate: positions far from the origin compared with
        // the lines' extent (a field at 4.5e6 m with a spacing of 1 m) would lose their shape,
        // so they are written as double (ASCII with 17 digits) when float would err by more than
        // 1e-6 of that extent.
        Vec3 lo{1e300, 1e300, 1e300}, hi{-1e300, -1e300, -1e300};
        double largest = 0;
        for (const auto& l : lines)
            for (const auto& p : l.points)
                for (int a = 0; a < 3; ++a) {
                    lo[a] = std::min(lo[a], p.position[a]);
                    hi[a] = std::max(hi[a], p.position[a]);
                    largest = std::max(largest, std::fabs(p.position[a]));
                }
        const double extent = npoints > 0 ? length(hi - lo) : 0;
        const bool wide = extent > 0 && largest * 6e-8 > 1e-6 * extent;
        out << "POINTS " << npoints << (wide ? " double\n" : " float\n");
        for (const auto& l : lines)
            for (const auto& p : l.points) {
                if (wide)
                    w.put3_double(p.position);
                else
                    w.put3(p.position);
            }
        w.end();
        out << "LINES " << ncells << ' ' << (ncells + npoints) << '\n';
        std::int32_t next = 0;
        for (const auto& l : lines) {
            if (l.points.empty()) continue;
            w.put(static_cast<std::int32_t>(l.points.size()));
            for (std::size_t i = 0; i < l.points.size(); ++i) w.put(next++);
        }
        w.end();
        // Attributes: one active SCALARS (cells) and VECTORS (points); every other array goes
        // in a FIELD block, which VTK's legacy reader loads without ReadAllScalars/Vectors.
        out << "CELL_DATA " << ncells << '\n';
        out << "SCALARS seed_id int 1\nLOOKUP_TABLE default\n";
        for (std::size_t i = 0; i < lines.size(); ++i)
            if (!lines[i].points.empty()) w.put(static_cast<std::int32_t>(i));
        w.end();
        out << "FIELD FieldData 2\n";
        auto cell_field = [&](const char* name, auto value_of) {
            out << name << " 1 " << ncells << " int\n";
            for (const auto& l : lines)
                if (!l.points.empty()) w.put(static_cast<std::int32_t>(value_of(l)));
            w.end();
        };
        cell_field("termination_begin", [](const Streamline& l) { return int(l.begin_reason); });
        cell_field("termination_end", [](const Streamline& l) { return int(l.end_reason); });

        out << "POINT_DATA " << npoints << '\n';
        out << "VECTORS velocity float\n";
        for (const auto& l : lines)
            for (const auto& p : l.points) w.put3(p.velocity);
        w.end();
        out << "FIELD FieldData " << (options.up ? 4 : 3) + (pathlines ? 1 : 0) << '\n';
        auto vector_field = [&](const char* name, auto value_of) {
            out << name << " 3 " << npoints << " float\n";
            for (const auto& l : lines)
                for (const auto& p : l.points) w.put3(value_of(p));
            w.end();
        };
        auto scalar_field = [&](const char* name, auto value_of) {
            out << name << " 1 " << npoints << " float\n";
            for (const auto& l : lines)
                for (const auto& p : l.points) w.put(float(value_of(p)));
            w.end();
        };
        vector_field("tangent", tangent_of);
        if (options.up) vector_field("up", [](const StreamlinePoint& p) { return p.up; });
        scalar_field("arc_length", [](const StreamlinePoint& p) { return p.arc_length; });
        scalar_field("l", [](const StreamlinePoint& p) { return p.l; });
        if (pathlines) {
            // The time at each point, in double: a time of 1e6 keeps its steps.
            out << "time 1 " << npoints << " double\n";
            for (const auto& l : lines)
                if (!l.points.empty())
                    for (std::size_t i = 0; i < l.points.size(); ++i)
                        w.put(l.is_pathline() ? l.times[i] : 0.0);
            w.end();
        }
    });
}

}  // namespace tracevol
