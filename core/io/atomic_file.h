// Writing an output file so that nobody ever sees half of it: data goes to a temporary name in
// the same directory and is renamed over the target only after a successful flush and close.
// Depends on core/util/error.
#pragma once

#include <functional>
#include <ostream>
#include <string>

namespace tracevol {

// Calls write(stream) on a temporary file beside `path`, then renames it to `path`. On any
// failure (including an exception from `write`) the temporary is removed, the old `path` is
// left untouched and Error(Io) (or the exception) propagates. Creates missing parent folders.
void write_file_atomically(const std::string& path,
                           const std::function<void(std::ostream&)>& write);

// The same for writers that need a file name rather than a stream (OpenImageIO picks the
// format by extension): calls write(tmp_path) with a hidden temporary beside `path` that keeps
// its extension (".frame.tmp-<host>-<pid>-<n>.png"), then renames it over `path`. The host is
// in the name because several hosts may write into one shared folder (a cluster's tasks).
void write_named_file_atomically(const std::string& path,
                                 const std::function<void(const std::string& tmp_path)>& write);

// Whether the file at `path` is a temporary of the functions above that nobody will finish:
// one of this host whose process is gone, or any untouched for `stale_minutes` (a writer
// touches its temporary as it writes). False for any other file.
bool is_abandoned_temporary(const std::string& path, int stale_minutes = 10);

}  // namespace tracevol
