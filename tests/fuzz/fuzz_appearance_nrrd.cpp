// libFuzzer target: NRRD appearance textures (read_appearance_nrrd, a spec's
// /views/I/appearance/file) on arbitrary bytes. Their limits are fixed (2048 texels per axis,
// 2^27 in all; no memory option). The texture must have the size the header check reports. An
// input with a '/' in it runs with external files off (fuzz_support.h says why).
#include <cstddef>
#include <cstdint>
#include <cstdlib>

#include "core/appearance/appearance_texture.h"
#include "core/util/error.h"
#include "tests/fuzz/fuzz_support.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
    const std::string path = tracevol::fuzz::write_input(data, size, "texture.nrrd");
    const bool external = tracevol::fuzz::external_files_stay_inside(data, size);
    try {
        const tracevol::Dims dims = tracevol::read_appearance_nrrd_dims(path, external);
        const tracevol::AppearanceTexture t = tracevol::read_appearance_nrrd(path, external);
        if (!(t.dims == dims) || t.rgba.size() != 4 * dims.count()) std::abort();
    } catch (const tracevol::Error& e) {
        tracevol::fuzz::note(e);
    }
    return 0;
}
