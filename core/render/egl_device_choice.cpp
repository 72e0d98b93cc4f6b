#include "core/render/egl_device_choice.h"

#include <cctype>

#include "core/util/error.h"

namespace tracevol {

namespace {

constexpr const char* kVariable = "TRACEVOL_EGL_DEVICE";

std::string trimmed(const std::string& s) {
    const std::size_t a = s.find_first_not_of(" \t\r\n");
    if (a == std::string::npos) return "";
    return s.substr(a, s.find_last_not_of(" \t\r\n") - a + 1);
}

// A device number: digits only, small enough for an int (no sign, no "1e3", no "0x1").
std::optional<int> small_number(const std::string& s) {
    if (s.empty() || s.size() > 6) return std::nullopt;
    for (char c : s)
        if (!std::isdigit(static_cast<unsigned char>(c))) return std::nullopt;
    return std::stoi(s);
}

std::vector<std::string> split_commas(const std::string& s) {
    std::vector<std::string> out;
    std::size_t at = 0;
    for (;;) {
        const std::size_t comma = s.find(',', at);
        out.push_back(
            trimmed(s.substr(at, comma == std::string::npos ? std::string::npos : comma - at)));
        if (comma == std::string::npos) return out;
        at = comma + 1;
    }
}

// A CUDA_VISIBLE_DEVICES entry CUDA takes: a number or a GPU-/MIG- UUID (CUDA stops at the
// first entry it does not take, so "0,-1,1" is just device 0).
bool cuda_entry(const std::string& e) {
    return small_number(e) || e.rfind("GPU-", 0) == 0 || e.rfind("MIG-", 0) == 0;
}

std::string device_list(const std::vector<EglDeviceFacts>& devices) {
    if (devices.empty()) return "this EGL lists no device";
    std::string s = "this host's EGL devices: ";
    for (std::size_t i = 0; i < devices.size(); ++i) {
        const EglDeviceFacts& d = devices[i];
        s += (i ? "; " : "") + std::to_string(i) + ": " + d.description;
        if (d.cuda) s += " [cuda:" + std::to_string(*d.cuda) + "]";
        if (!d.render_node.empty() && d.description.find(d.render_node) == std::string::npos)
            s += " [" + d.render_node + "]";
    }
    return s;
}

[[noreturn]] void unmet(const EglDeviceRequest& r, const std::string& why,
                        const std::vector<EglDeviceFacts>& devices) {
    throw Error(
        ErrorKind::InvalidArgument, kVariable,
        "'" + r.source.substr(r.source.find('=') + 1) + "' " + why + "; " + device_list(devices));
}

}  // namespace

EglDeviceRequest egl_device_request(const EnvLookup& env) {
    EglDeviceRequest r;
    auto get = [&](const char* name) -> std::optional<std::string> {
        const char* v = env ? env(name) : nullptr;
        if (v == nullptr) return std::nullopt;
        return std::string(v);
    };
    if (const auto v = get(kVariable); v && !trimmed(*v).empty()) {
        const std::string s = trimmed(*v);
        r.strict = true;
        r.source = std::string(kVariable) + "=" + s;
        if (const auto n = small_number(s)) {
            r.by = EglDeviceRequest::By::Index;
            r.index = *n;
        } else if (s.rfind("cuda:", 0) == 0 && small_number(s.substr(5))) {
            r.by = EglDeviceRequest::By::Cuda;
            r.index = *small_number(s.substr(5));
        } else if (s.front() == '/') {
            r.by = EglDeviceRequest::By::DrmFile;
            r.drm_file = s;
        } else {
            throw Error(ErrorKind::InvalidArgument, kVariable,
                        "'" + s +
                            "' names no EGL device: give its index in EGL's list (0, 1, ...), "
                            "cuda:N for the device CUDA numbers N, or its DRM file "
                            "(/dev/dri/renderD128)");
        }
        return r;
    }
    // CUDA_VISIBLE_DEVICES, even empty, is the word on which GPUs this process has: CUDA
    // numbers those it lists 0, 1, ...; the first is the task's.
    if (const auto v = get("CUDA_VISIBLE_DEVICES")) {
        r.source = "CUDA_VISIBLE_DEVICES=" + *v;
        const std::vector<std::string> entries = split_commas(*v);
        int count = 0;
        while (count < int(entries.size()) && cuda_entry(entries[std::size_t(count)])) ++count;
        if (count == 0) return r;  // "", "-1", "NoDevFiles": no GPU given
        r.by = EglDeviceRequest::By::Cuda;
        r.index = 0;
        r.visible_count = count;
        r.physical = small_number(entries[0]).value_or(-1);
        return r;
    }
    // Slurm's own numbers of the GPUs it gave the step (or job), where CUDA_VISIBLE_DEVICES
    // was unset: CUDA then numbers every GPU of the node.
    for (const char* name : {"SLURM_STEP_GPUS", "SLURM_JOB_GPUS"}) {
        const auto v = get(name);
        if (!v) continue;
        r.source = std::string(name) + "=" + *v;
        if (const auto n = small_number(split_commas(*v)[0])) {
            r.by = EglDeviceRequest::By::Cuda;
            r.index = *n;
            r.physical = *n;
        }
        return r;
    }
    return r;
}

EglDeviceChoice choose_egl_device(const EglDeviceRequest& r,
                                  const std::vector<EglDeviceFacts>& devices) {
    using By = EglDeviceRequest::By;
    switch (r.by) {
        case By::Default:
            return {-1, r.source.empty() ? std::string()
                                         : r.source + " names no GPU: the default device"};
        case By::Index:
            if (r.index >= 0 && r.index < int(devices.size())) return {r.index, r.source};
            unmet(r, "is not an EGL device index", devices);
        case By::DrmFile:
            for (std::size_t i = 0; i < devices.size(); ++i)
                if (devices[i].drm_file == r.drm_file || devices[i].render_node == r.drm_file)
                    return {int(i), r.source};
            unmet(r, "is no EGL device's DRM file", devices);
        case By::Cuda:
            break;
    }
    std::size_t with_cuda = 0;
    for (const EglDeviceFacts& d : devices) with_cuda += d.cuda.has_value();
    if (with_cuda == 0) {
        if (r.strict) unmet(r, "needs EGL_NV_device_cuda, which no EGL device has", devices);
        return {-1, r.source +
                        ": no EGL device has a CUDA number (EGL_NV_device_cuda), so the "
                        "default device"};
    }
    // NVIDIA's EGL numbers the devices CUDA_VISIBLE_DEVICES lets this process see, as CUDA
    // does; a driver that numbers more devices than it lists numbers every GPU, and the task's
    // is then the one with the entry's own number.
    int wanted = r.index;
    if (r.visible_count > 0 && r.physical >= 0 && int(with_cuda) > r.visible_count)
        wanted = r.physical;
    for (std::size_t i = 0; i < devices.size(); ++i)
        if (devices[i].cuda == wanted)
            return {int(i), "CUDA device " + std::to_string(wanted) + " (" + r.source + ")"};
    if (r.strict) unmet(r, "is no EGL device's CUDA number", devices);
    return {-1, r.source + ": no EGL device is CUDA device " + std::to_string(wanted) +
                    ", so the default device"};
}

}  // namespace tracevol
