// Which EGL device a render process draws on: `TRACEVOL_EGL_DEVICE`, else the GPU that CUDA or
// Slurm gave the process (`CUDA_VISIBLE_DEVICES`, `SLURM_STEP_GPUS`, `SLURM_JOB_GPUS`), matched
// to an EGL device by EGL_NV_device_cuda's CUDA ordinal or by its DRM device file. Pure
// functions over the environment and over what EGL said of each device, so the choice is
// tested without a GPU; core/render/egl_context.cpp asks EGL. Depends on core/util/error.h.
#pragma once

#include <functional>
#include <optional>
#include <string>
#include <vector>

namespace tracevol {

struct EglDeviceRequest {
    enum class By {
        Default,  // no request: GPUs before the software device, in EGL's order
        Index,    // an EGL device index (eglQueryDevicesEXT's order), as VTK's --egl-device-index
        Cuda,     // the device whose EGL_CUDA_DEVICE_NV is `index`
        DrmFile,  // the device whose DRM device or render node file is `drm_file`
    };
    By by = By::Default;
    int index = -1;
    std::string drm_file;
    // By::Cuda from CUDA_VISIBLE_DEVICES: how many devices it lists, and the first one's own
    // number where it is one (not a GPU-/MIG- UUID). CUDA numbers the listed devices 0, 1, ...
    // in this process; a driver whose EGL numbers every GPU instead is matched by that number.
    int visible_count = 0;
    int physical = -1;
    // From TRACEVOL_EGL_DEVICE: a request that cannot be met is an error. Otherwise the default
    // device is used, and the report says why.
    bool strict = false;
    std::string source;  // "TRACEVOL_EGL_DEVICE=cuda:1", "CUDA_VISIBLE_DEVICES=2,3"; "" if none
};

// An environment lookup (std::getenv, or a test's table); null for an unset variable.
using EnvLookup = std::function<const char*(const char*)>;

// The request, from TRACEVOL_EGL_DEVICE (`N`, `cuda:N` or a `/dev/dri/...` path), else the first
// entry of CUDA_VISIBLE_DEVICES (CUDA device 0 of this process), else of SLURM_STEP_GPUS, else
// of SLURM_JOB_GPUS (a GPU index, CUDA's when CUDA_VISIBLE_DEVICES is unset). Throws
// Error(InvalidArgument, "TRACEVOL_EGL_DEVICE") for a value of none of those forms. A Slurm or
// CUDA value that names no device (empty, "NoDevFiles", "-1") is no request.
EglDeviceRequest egl_device_request(const EnvLookup& env);

// What EGL said of one device (eglQueryDeviceStringEXT / eglQueryDeviceAttribEXT).
struct EglDeviceFacts {
    bool software = false;    // EGL_MESA_device_software
    std::optional<int> cuda;  // EGL_CUDA_DEVICE_NV (EGL_NV_device_cuda)
    std::string drm_file;     // EGL_DRM_DEVICE_FILE_EXT, e.g. /dev/dri/card1
    std::string render_node;  // EGL_DRM_RENDER_NODE_FILE_EXT, e.g. /dev/dri/renderD129
    std::string description;  // for messages: "device 2 of 3 (/dev/dri/card1) NVIDIA ..."
};

struct EglDeviceChoice {
    int index = -1;  // the device to use; -1: none chosen, the default order
    // For the report: what chose it ("CUDA device 0 of CUDA_VISIBLE_DEVICES=2"), or why the
    // request was not met and the default used.
    std::string reason;
};

// The device `request` names among `devices`. Throws Error(InvalidArgument,
// "TRACEVOL_EGL_DEVICE") when a strict request names none of them (the message lists them).
EglDeviceChoice choose_egl_device(const EglDeviceRequest& request,
                                  const std::vector<EglDeviceFacts>& devices);

}  // namespace tracevol
