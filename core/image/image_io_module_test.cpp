// The image module's loader: where it looks, what a missing or broken module says, and that the
// module this build made loads and speaks this build's ABI.
#include "core/image/image_io_module.h"

#include <gtest/gtest.h>
#include <unistd.h>

#include <algorithm>
#include <filesystem>
#include <fstream>
#include <string>

#include "core/util/error.h"

namespace tracevol {
namespace {

namespace fs = std::filesystem;

// The Error that body() throws; fails the test when it throws none.
template <typename Body>
Error error_of(Body&& body) {
    try {
        body();
    } catch (const Error& e) {
        return e;
    }
    ADD_FAILURE() << "no Error thrown";
    return Error(ErrorKind::Internal, "", "");
}

TEST(ImageIoModule, SearchesBesideTheExecutableThenLibTracevolThenThisBuild) {
    const std::vector<std::string> c = image_module_candidates();
    ASSERT_GE(c.size(), 3u);
    const fs::path exe = fs::read_symlink("/proc/self/exe");
    EXPECT_EQ(c[0], (exe.parent_path() / kImageModuleName).string());
    EXPECT_EQ(c[1], (exe.parent_path().parent_path() / "lib/tracevol" / kImageModuleName).string());
    for (const std::string& p : c) EXPECT_TRUE(fs::path(p).is_absolute()) << p;
    EXPECT_TRUE(fs::is_regular_file(c.back())) << c.back() << ": the build tree's module";
}

TEST(ImageIoModule, AMissingModuleIsAnErrorNamingItWhereItLookedAndTheFix) {
    const std::string path = "/nonexistent/" + std::string(kImageModuleName);
    const Error e = error_of([&] { load_image_module_at(path); });
    EXPECT_EQ(e.kind(), ErrorKind::Io);
    EXPECT_EQ(e.context(), path);
    EXPECT_NE(e.message().find("cannot load the image I/O module"), std::string::npos)
        << e.message();
    EXPECT_NE(e.message().find("--target tracevol_image_oiio"), std::string::npos) << e.message();
}

TEST(ImageIoModule, AFileThatIsNoLibraryIsAnErrorNotACrash) {
    const fs::path path =
        fs::temp_directory_path() / ("tracevol_not_a_module_" + std::to_string(::getpid()) + ".so");
    std::ofstream(path) << "this is not an ELF file\n";
    const Error e = error_of([&] { load_image_module_at(path.string()); });
    fs::remove(path);
    EXPECT_EQ(e.kind(), ErrorKind::Io);
    EXPECT_EQ(e.context(), path.string());
    EXPECT_NE(e.message().find("cannot load"), std::string::npos) << e.message();
}

TEST(ImageIoModule, ALibraryWithoutTheEntryIsRefusedByName) {
    // zlib loads, but is no module of ours.
    const Error e = error_of([] { load_image_module_at("libz.so.1"); });
    EXPECT_EQ(e.kind(), ErrorKind::Io);
    EXPECT_NE(e.message().find("no symbol tracevol_image_codec"), std::string::npos) << e.message();
}

TEST(ImageIoModule, LoadsOnceAndSaysWhatItCost) {
    image_codec::Codec& codec = image_codec_module();
    EXPECT_EQ(codec.library_version().rfind("OpenImageIO ", 0), 0u) << codec.library_version();
    double waited = -1;
    EXPECT_EQ(&image_codec_module(&waited), &codec);  // the same codec, no second load
    EXPECT_GE(waited, 0.0);
    const ImageModuleLoad m = image_module_load();
    EXPECT_TRUE(m.started);
    EXPECT_TRUE(m.loaded);
    EXPECT_TRUE(m.error.empty()) << m.error;
    EXPECT_GT(m.load_seconds, 0.0);
    const std::vector<std::string> c = image_module_candidates();
    EXPECT_NE(std::find(c.begin(), c.end(), m.path), c.end()) << m.path;
    start_image_io_load();  // after a load: nothing more happens
    EXPECT_EQ(image_module_load().load_seconds, m.load_seconds);
}

}  // namespace
}  // namespace tracevol
