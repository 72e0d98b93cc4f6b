// A one-line description of the machine for benchmark output (CPU model, cores, host), and
// the process's own figures a benchmark reports: CPU time and peak resident memory.
#pragma once

#include <cstdint>
#include <string>

namespace tracevol::cli {

std::string machine_description();

// CPU seconds of the whole process, all threads: on a shared machine the wall time grows with
// the others' load, the CPU time much less.
double cpu_seconds();

// Sets the kernel's high-water mark of this process's resident memory back to its current RSS
// (/proc/self/clear_refs, Linux >= 4.0); false where that is not allowed.
bool reset_peak_rss();
// VmHWM of /proc/self/status in bytes; 0 if unreadable.
std::uint64_t peak_rss_bytes();
// Gives the heap's free memory back to the system (glibc's malloc_trim; elsewhere nothing), so
// that an RSS measured next does not count what earlier work freed.
void release_free_heap();

}  // namespace tracevol::cli
