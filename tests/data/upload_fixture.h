// The smallest field an upload test sends: a 2 x 2 x 2 NRRD of (1, 0, 0) vectors, and a spec
// whose job is short (one seed, lines.vtk only, no frames). Shared by the job service's tests
// and the server's upload tests, which both build headers that name other files from it.
#pragma once

#include <cstring>
#include <string>

namespace tracevol_test {

// The NRRD header's lines, without the blank line that ends it (a test adds "data file: ..."
// lines first, or just "\n").
inline const std::string kNrrdHeader =
    "NRRD0004\ntype: float\ndimension: 4\nsizes: 3 2 2 2\nendian: little\nencoding: raw\n";

// The 8 samples' bytes, little-endian float32 (the test hosts are little-endian).
inline std::string uniform_samples() {
    std::string out;
    for (int i = 0; i < 8; ++i) {
        for (const float v : {1.0f, 0.0f, 0.0f}) {
            char b[4];
            std::memcpy(b, &v, 4);
            out.append(b, 4);
        }
    }
    return out;
}

inline const std::string kUploadSpec = R"({"version": 1, "field": "flow.nrrd",
    "lines": {"source": "seeds", "seeds": [[0.5, 0.5, 0.5]]},
    "output": {"png": false, "lines_vtk": true}})";

}  // namespace tracevol_test
