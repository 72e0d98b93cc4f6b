// Shared by the libFuzzer targets (tests/fuzz/fuzz_*.cpp, one LLVMFuzzerTestOneInput each): the
// input written to a file in a private temporary folder (the readers take paths), the memory
// limit every reader runs under, and checks on what a reader returned. A target catches only
// tracevol::Error; anything else escapes and libFuzzer reports it. Depends on core/ headers.
#pragma once

#include <stdlib.h>
#include <unistd.h>

#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <string>

#include "core/field/readers/field_reader.h"
#include "core/field/vector_field.h"
#include "core/util/error.h"

namespace tracevol::fuzz {

// Far below the 8 GiB default, so that a header declaring a large grid is refused (or
// allocated) quickly; libFuzzer's -malloc_limit_mb (tests/fuzz/run_fuzzers.sh) catches a reader
// that allocates past it.
inline constexpr std::uint64_t kMemoryLimit = std::uint64_t(64) << 20;

inline ReadOptions read_options() {
    ReadOptions o;
    o.memory_limit = kMemoryLimit;
    // A mesh's automatic resample grid is capped well below what the limit allows, so that an
    // input runs in milliseconds; the point location is exercised all the same.
    o.resample.max_points = 1 << 15;
    return o;
}

// A folder of this process's own, removed at exit (not after a crash: the input is in
// libFuzzer's crash-* file anyway). Relative names inside an input (an NRRD "data file") resolve
// here, so they can only reach the input itself.
class ScratchFolder {
public:
    ScratchFolder() {
        // Memory (/dev/shm) where there is one: every input is a file written and read once.
        std::string tmpl = "/dev/shm/tracevol-fuzz-XXXXXX";
        if (::mkdtemp(tmpl.data()) != nullptr) {
            path_ = tmpl;
            return;
        }
        tmpl = (std::filesystem::temp_directory_path() / "tracevol-fuzz-XXXXXX");
        if (::mkdtemp(tmpl.data()) == nullptr) {
            std::perror("tracevol fuzz: mkdtemp");
            std::abort();
        }
        path_ = tmpl;
    }
    ~ScratchFolder() {
        std::error_code ec;
        std::filesystem::remove_all(path_, ec);
    }
    const std::filesystem::path& path() const { return path_; }

private:
    std::filesystem::path path_;
};

// Writes the input to <scratch>/<name>, in place of the last one, and returns the path.
inline std::string write_input(const std::uint8_t* data, std::size_t size,
                               const std::string& name) {
    static ScratchFolder folder;
    const std::string path = (folder.path() / name).string();
    // A new file each time, not the old one truncated: ext4 writes a file truncated to zero
    // back to disk when it is closed (auto_da_alloc), which made the readers' targets wait on
    // the disk for most of each run.
    std::remove(path.c_str());
    std::FILE* f = std::fopen(path.c_str(), "wb");
    if (f == nullptr || (size > 0 && std::fwrite(data, 1, size, f) != size) ||
        std::fclose(f) != 0) {
        std::perror(("tracevol fuzz: writing " + path).c_str());
        std::abort();
    }
    return path;
}

// Whether an NRRD input may use detached data (ReadOptions::allow_external_files): only when it
// holds no '/', so that every name it gives resolves inside the scratch folder, where the only
// file is the input itself; otherwise the fuzzer could read /dev/zero or wait on a FIFO. Inputs
// with a '/' run with external files off, as the server reads uploads.
inline bool external_files_stay_inside(const std::uint8_t* data, std::size_t size) {
    return size == 0 || std::memchr(data, '/', size) == nullptr;
}

// An error the input deserved: silent, unless TRACEVOL_FUZZ_VERBOSE is set (to see which seeds a
// reader accepts: fuzz_NAME -runs=0 corpus/NAME).
inline void note(const Error& e) {
    static const bool verbose = std::getenv("TRACEVOL_FUZZ_VERBOSE") != nullptr;
    if (verbose) std::fprintf(stderr, "tracevol::Error: %s\n", e.what());
}

// What every field a reader returns must satisfy; a violation aborts (a finding). Samples the
// field at a few points too, so the sampler meets whatever the reader let through.
inline void check_field(const VectorField& field) {
    const Dims d = field.dims();
    if (d.x < 1 || d.y < 1 || d.z < 1) std::abort();
    if (field.data().size() != 3 * field.num_samples()) std::abort();
    if (field.data().size() * sizeof(float) > kMemoryLimit) std::abort();
    // A box a double can hold, with room between neighbouring samples (grid_geometry_problem).
    const Box box = field.bounds();
    if (!is_finite(box.lo) || !is_finite(box.hi) || !is_finite(box.hi - box.lo)) std::abort();
    for (int a = 0; a < 3; ++a) {
        if (d[a] > 1 && !(box.hi[a] > box.lo[a])) std::abort();
    }
    for (double t : {0.0, 0.37, 0.5, 1.0}) {
        Vec3 v;
        (void)field.sample(box.lo + (box.hi - box.lo) * t, &v);
    }
}

}  // namespace tracevol::fuzz
