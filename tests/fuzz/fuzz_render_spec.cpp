// libFuzzer target: the render spec parser (parse_render_spec: JSON text to RenderSpec, every
// error with its JSON pointer). A spec it accepts must survive the documented round trip: its
// resolved spec parses again and resolves to the same JSON.
#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <string>

#include "core/util/error.h"
#include "jobs/spec/spec_json.h"
#include "tests/fuzz/fuzz_support.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
    const std::string text(reinterpret_cast<const char*>(data), size);
    tracevol::RenderSpec spec;
    try {
        spec = tracevol::parse_render_spec(text, "fuzz");
    } catch (const tracevol::Error& e) {
        tracevol::fuzz::note(e);
        return 0;
    }
    const std::string resolved = tracevol::resolved_spec_json(spec).dump();
    try {
        const std::string again =
            tracevol::resolved_spec_json(tracevol::parse_render_spec(resolved, "resolved")).dump();
        if (again != resolved) {
            std::fprintf(stderr, "round trip changed the resolved spec:\n%s\n%s\n",
                         resolved.c_str(), again.c_str());
            std::abort();
        }
    } catch (const tracevol::Error& e) {
        std::fprintf(stderr, "the resolved spec does not parse: %s\n%s\n", e.what(),
                     resolved.c_str());
        std::abort();
    }
    return 0;
}
