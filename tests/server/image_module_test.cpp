// The server and its image module (libtracevol_image_oiio.so, OpenImageIO): loaded once per
// process, at start-up, so that every job's report names the same one load.
#include "tests/server/server_support.h"

namespace {

using namespace tracevol_server_test;

TEST_F(ServerTest, LoadsTheImageModuleOncePerProcess) {
    Server s(dir_ / "data");
    auto c = s.client();
    std::vector<json> loads;
    for (int job = 0; job < 2; ++job) {
        const std::string id = submit(c, spec(1, 16));
        const json done = wait_state(c, id, {"succeeded", "failed"});
        ASSERT_EQ(done["state"], "succeeded") << done.dump();
        ASSERT_TRUE(done["report"]["image_io"].is_object()) << done["report"].dump();
        loads.push_back(done["report"]["image_io"]);
    }
    EXPECT_GT(loads[0]["load_seconds"].get<double>(), 0.0);
    // One load: the same figure in both reports, and the second job had nothing to wait for.
    EXPECT_EQ(loads[1]["load_seconds"], loads[0]["load_seconds"]);
    EXPECT_EQ(loads[1]["module"], loads[0]["module"]);
    EXPECT_LT(loads[1]["frames_waited_seconds"].get<double>(), 0.05);
}

}  // namespace
