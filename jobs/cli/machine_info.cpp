#include "jobs/cli/machine_info.h"

#include <unistd.h>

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

}  // namespace tracevol::cli
