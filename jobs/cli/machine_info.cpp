#include "jobs/cli/machine_info.h"

#include <time.h>
#include <unistd.h>
#if defined(__GLIBC__)
#include <malloc.h>
#endif

#include <cstdlib>
#include <fstream>
#include <thread>

namespace tracevol::cli {

std::string machine_description() {
    std::string model = "unknown CPU";
    std::ifstream cpu("/proc/cpuinfo");
    for (std::string line; std::getline(cpu, line);) {
        if (line.rfind("model name", 0) == 0) {
            const auto colon = line.find(':');
            if (colon != std::string::npos) model = line.substr(colon + 2);
            break;
        }
    }
    char host[256] = "?";
    gethostname(host, sizeof host - 1);
    return model + ", " + std::to_string(std::thread::hardware_concurrency()) +
           " hardware threads, host " + host;
}

double cpu_seconds() {
    timespec t{};
    clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &t);
    return double(t.tv_sec) + 1e-9 * double(t.tv_nsec);
}

bool reset_peak_rss() {
    std::ofstream f("/proc/self/clear_refs");
    return bool(f << "5") && bool(f.flush());
}

std::uint64_t peak_rss_bytes() {
    std::ifstream f("/proc/self/status");
    for (std::string line; std::getline(f, line);) {
        if (line.rfind("VmHWM:", 0) == 0) return std::uint64_t(std::atoll(line.c_str() + 6)) * 1024;
    }
    return 0;
}

void release_free_heap() {
#if defined(__GLIBC__)
    malloc_trim(0);
#endif
}

}  // namespace tracevol::cli
