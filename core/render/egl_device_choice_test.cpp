// The choice of EGL device as pure functions: what the environment asks for (TRACEVOL_EGL_DEVICE,
// CUDA_VISIBLE_DEVICES, SLURM_STEP_GPUS, SLURM_JOB_GPUS, in that order) and which device of a
// host's list that is, on made-up lists of GPU nodes (no GPU is needed to run these).
#include "core/render/egl_device_choice.h"

#include <gtest/gtest.h>

#include <map>

#include "core/util/error.h"

namespace tracevol {
namespace {

using By = EglDeviceRequest::By;

EglDeviceRequest request_from(const std::map<std::string, std::string>& env) {
    return egl_device_request([&](const char* name) -> const char* {
        const auto it = env.find(name);
        return it == env.end() ? nullptr : it->second.c_str();
    });
}

std::string request_error(const std::map<std::string, std::string>& env) {
    try {
        request_from(env);
    } catch (const Error& e) {
        EXPECT_EQ(e.kind(), ErrorKind::InvalidArgument);
        EXPECT_EQ(e.context(), "TRACEVOL_EGL_DEVICE");
        return e.what();
    }
    ADD_FAILURE() << "accepted";
    return "";
}

// A node's EGL list as glvnd gives it with NVIDIA's and Mesa's vendors: NVIDIA's GPUs (CUDA
// numbers as given), then Mesa's software device; DRM files for every GPU.
std::vector<EglDeviceFacts> node(const std::vector<std::optional<int>>& cuda) {
    std::vector<EglDeviceFacts> d;
    for (std::size_t i = 0; i < cuda.size(); ++i) {
        EglDeviceFacts f;
        f.cuda = cuda[i];
        f.drm_file = "/dev/dri/card" + std::to_string(i + 1);
        f.render_node = "/dev/dri/renderD" + std::to_string(128 + i);
        f.description = f.drm_file;
        d.push_back(f);
    }
    EglDeviceFacts sw;
    sw.software = true;
    sw.description = "software, EGL_MESA_device_software";
    d.push_back(sw);
    return d;
}

TEST(EglDeviceRequest, NothingSetIsTheDefault) {
    const EglDeviceRequest r = request_from({});
    EXPECT_EQ(r.by, By::Default);
    EXPECT_TRUE(r.source.empty());
    EXPECT_EQ(choose_egl_device(r, node({0, 1})).index, -1);
}

TEST(EglDeviceRequest, TracevolEglDeviceFormsAndItsPrecedence) {
    // It wins over what Slurm and CUDA say.
    const std::map<std::string, std::string> slurm = {{"CUDA_VISIBLE_DEVICES", "3"},
                                                      {"SLURM_STEP_GPUS", "3"}};
    auto with = [&](const std::string& v) {
        auto env = slurm;
        env["TRACEVOL_EGL_DEVICE"] = v;
        return request_from(env);
    };
    EglDeviceRequest r = with("2");
    EXPECT_EQ(r.by, By::Index);
    EXPECT_EQ(r.index, 2);
    EXPECT_TRUE(r.strict);
    EXPECT_EQ(r.source, "TRACEVOL_EGL_DEVICE=2");
    r = with(" cuda:1 ");
    EXPECT_EQ(r.by, By::Cuda);
    EXPECT_EQ(r.index, 1);
    EXPECT_EQ(r.visible_count, 0);  // CUDA's number as given: no CUDA_VISIBLE_DEVICES reading
    r = with("/dev/dri/renderD129");
    EXPECT_EQ(r.by, By::DrmFile);
    EXPECT_EQ(r.drm_file, "/dev/dri/renderD129");
    EXPECT_EQ(with("").by, By::Cuda);  // empty is unset: CUDA_VISIBLE_DEVICES decides
}

TEST(EglDeviceRequest, AMalformedTracevolEglDeviceIsAClearError) {
    for (const std::string bad :
         {"gpu1", "-1", "1.5", "0x1", "cuda:", "cuda:x", "cuda:-1", "99999999999", "1,2"}) {
        const std::string what = request_error({{"TRACEVOL_EGL_DEVICE", bad}});
        EXPECT_NE(what.find("'" + bad + "' names no EGL device"), std::string::npos) << what;
        EXPECT_NE(what.find("cuda:N"), std::string::npos) << what;
    }
}

TEST(EglDeviceRequest, CudaVisibleDevicesFirstEntryIsCudaDeviceZero) {
    EglDeviceRequest r = request_from({{"CUDA_VISIBLE_DEVICES", "2,3"}, {"SLURM_STEP_GPUS", "7"}});
    EXPECT_EQ(r.by, By::Cuda);
    EXPECT_EQ(r.index, 0);
    EXPECT_EQ(r.visible_count, 2);
    EXPECT_EQ(r.physical, 2);
    EXPECT_FALSE(r.strict);
    EXPECT_EQ(r.source, "CUDA_VISIBLE_DEVICES=2,3");
    // A UUID: CUDA device 0 still; its own number unknown.
    r = request_from({{"CUDA_VISIBLE_DEVICES", "GPU-8f2c1e3a-0000-1111-2222-333344445555,1"}});
    EXPECT_EQ(r.by, By::Cuda);
    EXPECT_EQ(r.index, 0);
    EXPECT_EQ(r.physical, -1);
    // CUDA stops at an entry it does not take: "1,-1,0" is one device.
    EXPECT_EQ(request_from({{"CUDA_VISIBLE_DEVICES", "1,-1,0"}}).visible_count, 1);
}

TEST(EglDeviceRequest, CudaVisibleDevicesThatNamesNoDeviceIsNoRequest) {
    for (const std::string none : {"", "-1", "NoDevFiles", " "}) {
        const EglDeviceRequest r =
            request_from({{"CUDA_VISIBLE_DEVICES", none}, {"SLURM_JOB_GPUS", "1"}});
        EXPECT_EQ(r.by, By::Default) << "'" << none << "'";
        const EglDeviceChoice c = choose_egl_device(r, node({0, 1}));
        EXPECT_EQ(c.index, -1);
        EXPECT_NE(c.reason.find("names no GPU"), std::string::npos) << c.reason;
    }
}

TEST(EglDeviceRequest, SlurmGpusWithoutCudaVisibleDevices) {
    EglDeviceRequest r = request_from({{"SLURM_STEP_GPUS", "3,5"}, {"SLURM_JOB_GPUS", "1"}});
    EXPECT_EQ(r.by, By::Cuda);
    EXPECT_EQ(r.index, 3);
    EXPECT_EQ(r.source, "SLURM_STEP_GPUS=3,5");
    r = request_from({{"SLURM_JOB_GPUS", "1"}});
    EXPECT_EQ(r.index, 1);
    EXPECT_EQ(r.source, "SLURM_JOB_GPUS=1");
    EXPECT_EQ(request_from({{"SLURM_JOB_GPUS", "(null)"}}).by, By::Default);
}

// glvnd's order is not CUDA's: the device is found by its CUDA number, not its place.
TEST(EglDeviceChoice, CudaNumberPicksTheDeviceWhateverItsPlace) {
    const auto devices = node({2, 0, 3, 1});
    const EglDeviceChoice c = choose_egl_device(request_from({{"SLURM_STEP_GPUS", "3"}}), devices);
    EXPECT_EQ(c.index, 2);
    EXPECT_EQ(c.reason, "CUDA device 3 (SLURM_STEP_GPUS=3)");
    EXPECT_EQ(choose_egl_device(request_from({{"TRACEVOL_EGL_DEVICE", "cuda:1"}}), devices).index,
              3);
}

// Slurm with cgroups gives a task GPU 2 as CUDA_VISIBLE_DEVICES=2 (or 0): NVIDIA's EGL numbers
// the one device the process may use 0, as CUDA does.
TEST(EglDeviceChoice, CudaVisibleDevicesWithADriverThatNumbersOnlyTheVisible) {
    const auto devices = node({std::nullopt, std::nullopt, 0, std::nullopt});
    const EglDeviceChoice c =
        choose_egl_device(request_from({{"CUDA_VISIBLE_DEVICES", "2"}}), devices);
    EXPECT_EQ(c.index, 2);
    EXPECT_EQ(c.reason, "CUDA device 0 (CUDA_VISIBLE_DEVICES=2)");
}

// A driver that numbers every GPU though only one is listed: the entry's own number.
TEST(EglDeviceChoice, CudaVisibleDevicesWithADriverThatNumbersEveryGpu) {
    const auto devices = node({1, 0, 3, 2});
    EXPECT_EQ(choose_egl_device(request_from({{"CUDA_VISIBLE_DEVICES", "2"}}), devices).index, 3);
    // Two listed, two numbered: the numbers are CUDA's of this process; the first is 0.
    const auto two = node({1, 0});
    EXPECT_EQ(choose_egl_device(request_from({{"CUDA_VISIBLE_DEVICES", "5,4"}}), two).index, 1);
}

// Mesa's devices have no CUDA numbers: the default device, and the report says why.
TEST(EglDeviceChoice, WithoutNvDeviceCudaTheDefaultDeviceAndWhy) {
    const auto devices = node({std::nullopt});
    const EglDeviceChoice c =
        choose_egl_device(request_from({{"CUDA_VISIBLE_DEVICES", "0"}}), devices);
    EXPECT_EQ(c.index, -1);
    EXPECT_NE(c.reason.find("CUDA_VISIBLE_DEVICES=0: no EGL device has a CUDA number"),
              std::string::npos)
        << c.reason;
    // No device with that number: the default too.
    const EglDeviceChoice d =
        choose_egl_device(request_from({{"SLURM_JOB_GPUS", "4"}}), node({0, 1}));
    EXPECT_EQ(d.index, -1);
    EXPECT_NE(d.reason.find("no EGL device is CUDA device 4"), std::string::npos) << d.reason;
}

TEST(EglDeviceChoice, IndexAndDrmFile) {
    const auto devices = node({0, 1});
    EXPECT_EQ(choose_egl_device(request_from({{"TRACEVOL_EGL_DEVICE", "2"}}), devices).index, 2);
    EXPECT_EQ(
        choose_egl_device(request_from({{"TRACEVOL_EGL_DEVICE", "/dev/dri/renderD129"}}), devices)
            .index,
        1);
    EXPECT_EQ(
        choose_egl_device(request_from({{"TRACEVOL_EGL_DEVICE", "/dev/dri/card1"}}), devices).index,
        0);
}

// TRACEVOL_EGL_DEVICE is a demand: a device it does not name is an error listing the devices.
TEST(EglDeviceChoice, AStrictRequestThatNamesNoDeviceIsAnErrorListingTheDevices) {
    const auto devices = node({0, std::nullopt});
    for (const auto& [value, why] : std::vector<std::pair<std::string, std::string>>{
             {"3", "'3' is not an EGL device index"},
             {"cuda:5", "'cuda:5' is no EGL device's CUDA number"},
             {"/dev/dri/renderD200", "'/dev/dri/renderD200' is no EGL device's DRM file"}}) {
        try {
            choose_egl_device(request_from({{"TRACEVOL_EGL_DEVICE", value}}), devices);
            ADD_FAILURE() << value << " accepted";
        } catch (const Error& e) {
            const std::string what = e.what();
            EXPECT_EQ(e.kind(), ErrorKind::InvalidArgument);
            EXPECT_EQ(what.rfind("TRACEVOL_EGL_DEVICE: " + why, 0), 0u) << what;
            EXPECT_NE(what.find("0: /dev/dri/card1 [cuda:0] [/dev/dri/renderD128]"),
                      std::string::npos)
                << what;
            EXPECT_NE(what.find("2: software, EGL_MESA_device_software"), std::string::npos)
                << what;
        }
    }
    try {
        choose_egl_device(request_from({{"TRACEVOL_EGL_DEVICE", "cuda:0"}}), node({std::nullopt}));
        ADD_FAILURE() << "cuda:0 accepted without EGL_NV_device_cuda";
    } catch (const Error& e) {
        EXPECT_NE(std::string(e.what()).find("needs EGL_NV_device_cuda"), std::string::npos);
    }
}

}  // namespace
}  // namespace tracevol
