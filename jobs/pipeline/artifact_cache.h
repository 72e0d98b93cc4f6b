// Filling one artifact of a cache folder that many processes on many hosts read and fill at
// once (a shared filesystem, NFS included). Correctness rests on one rule: an artifact appears
// under its name only by rename(2) of a complete file (write_file_atomically), so a reader
// sees all of it or nothing. A lock file beside it only saves work: the first builder creates
// ".NAME.lock" with O_CREAT|O_EXCL and touches it while it builds; the others wait and read
// what it made; a lock whose mtime stops changing for stale_seconds is a dead builder's and is
// removed. A wrongly broken lock costs a second build of the same bytes, never a torn file.
// No flock/fcntl locks (docs/cluster.md says why). Depends on core/util/error.
#pragma once

#include <functional>
#include <string>

namespace tracevol {

struct ArtifactLockOptions {
    double heartbeat_seconds = 2;  // how often a builder touches its lock
    double stale_seconds = 30;     // a lock whose mtime has not changed for this long is dead
    double poll_seconds = 0.05;    // how often a waiter looks again
};

enum class ArtifactSource { Cache, Built };

// The lock file of the artifact at `path`: ".NAME.lock" beside it.
std::string artifact_lock_path(const std::string& path);

// Returns Cache when load() read the artifact (at once, or after waiting for the builder that
// held its lock), Built when this process built it with build() (which must save it by
// rename, as write_file_atomically does) while holding the lock. check() is called while
// waiting (throw from it to stop: cancellation). Exceptions from build() propagate after the
// lock is released.
ArtifactSource load_or_build(const std::string& path, const std::function<bool()>& load,
                             const std::function<void()>& build,
                             const std::function<void()>& check = {},
                             const ArtifactLockOptions& options = {});

}  // namespace tracevol
