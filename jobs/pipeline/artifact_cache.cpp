#include "jobs/pipeline/artifact_cache.h"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <atomic>
#include <cerrno>
#include <chrono>
#include <condition_variable>
#include <cstring>
#include <filesystem>
#include <mutex>
#include <random>
#include <thread>

#include "core/util/error.h"

namespace tracevol {

namespace fs = std::filesystem;

namespace {

using Clock = std::chrono::steady_clock;

std::string host_name() {
    char h[256] = {0};
    if (::gethostname(h, sizeof h - 1) != 0) return "unknown";
    return h;
}

// Who holds a lock: host, pid and a random number (pids repeat across hosts).
std::string lock_owner() {
    static const std::string nonce = std::to_string(std::random_device{}());
    return host_name() + " " + std::to_string(::getpid()) + " " + nonce + "\n";
}

// O_EXCL creation is atomic on local filesystems and on NFSv3 and later (the server does it).
bool try_create_lock(const std::string& lock, const std::string& owner) {
    const int fd = ::open(lock.c_str(), O_WRONLY | O_CREAT | O_EXCL, 0644);
    if (fd < 0) {
        if (errno == EEXIST) return false;
        throw Error(ErrorKind::Io, lock,
                    std::string("cannot create lock: ") + std::strerror(errno));
    }
    const ssize_t n = ::write(fd, owner.data(), owner.size());
    ::close(fd);
    if (n != ssize_t(owner.size())) {
        ::unlink(lock.c_str());
        throw Error(ErrorKind::Io, lock, "cannot write lock");
    }
    return true;
}

std::string read_small(const std::string& path) {
    const int fd = ::open(path.c_str(), O_RDONLY);
    if (fd < 0) return "";
    char buf[512];
    const ssize_t n = ::read(fd, buf, sizeof buf);
    ::close(fd);
    return n > 0 ? std::string(buf, std::size_t(n)) : "";
}

// Touches the lock while the build runs: its changing mtime is what tells waiters it lives.
// Only the server's clock is compared with itself, never with a waiter's (utimensat(NULL)
// asks an NFS server to set its own time).
class Heartbeat {
public:
    Heartbeat(std::string lock, double seconds) : lock_(std::move(lock)) {
        thread_ = std::thread([this, seconds] {
            std::unique_lock<std::mutex> l(m_);
            while (!cv_.wait_for(l, std::chrono::duration<double>(seconds), [&] { return stop_; }))
                ::utimensat(AT_FDCWD, lock_.c_str(), nullptr, 0);
        });
    }
    ~Heartbeat() {
        {
            std::lock_guard<std::mutex> l(m_);
            stop_ = true;
        }
        cv_.notify_all();
        thread_.join();
    }

private:
    std::string lock_;
    std::mutex m_;
    std::condition_variable cv_;
    bool stop_ = false;
    std::thread thread_;
};

// Removes a dead builder's lock: renamed first to a name of our own, so that of two waiters
// that both judged it stale only one removes it; the other's rename fails (ENOENT).
void break_stale_lock(const std::string& lock, const std::string& seen_owner) {
    static std::atomic<unsigned> n{0};
    const std::string aside = lock + ".stale-" + host_name() + "-" + std::to_string(::getpid()) +
                              "-" + std::to_string(n++);
    if (::rename(lock.c_str(), aside.c_str()) != 0) return;
    // A new builder's lock taken between our look and the rename goes back (rare; at worst the
    // artifact is built twice, each copy complete).
    if (read_small(aside) != seen_owner) {
        if (::link(aside.c_str(), lock.c_str()) != 0) { /* a third took it: fine */
        }
    }
    ::unlink(aside.c_str());
}

}  // namespace

std::string artifact_lock_path(const std::string& path) {
    const fs::path p(path);
    return (p.parent_path() / ("." + p.filename().string() + ".lock")).string();
}

ArtifactSource load_or_build(const std::string& path, const std::function<bool()>& load,
                             const std::function<void()>& build, const std::function<void()>& check,
                             const ArtifactLockOptions& options) {
    if (load()) return ArtifactSource::Cache;
    const std::string lock = artifact_lock_path(path);
    const std::string owner = lock_owner();
    // Waiting: the lock's mtime and owner as last seen, and when (our clock) they last changed.
    std::string seen_owner;
    struct timespec seen_mtime = {0, 0};
    auto last_change = Clock::now();
    for (;;) {
        if (try_create_lock(lock, owner)) break;
        if (check) check();
        struct stat st;
        if (::stat(lock.c_str(), &st) != 0) continue;  // released just now: look again
        const std::string who = read_small(lock);
        if (who != seen_owner || st.st_mtim.tv_sec != seen_mtime.tv_sec ||
            st.st_mtim.tv_nsec != seen_mtime.tv_nsec) {
            seen_owner = who;
            seen_mtime = st.st_mtim;
            last_change = Clock::now();
        } else if (std::chrono::duration<double>(Clock::now() - last_change).count() >
                   options.stale_seconds) {
            break_stale_lock(lock, seen_owner);
            continue;
        }
        std::this_thread::sleep_for(std::chrono::duration<double>(options.poll_seconds));
        if (load()) return ArtifactSource::Cache;
    }
    // Ours. The builder before us may have finished between our load and our lock.
    struct Release {
        const std::string& lock;
        const std::string& owner;
        ~Release() {
            // Only our own lock: one broken as stale and taken by another stays theirs.
            if (read_small(lock) == owner) ::unlink(lock.c_str());
        }
    } release{lock, owner};
    if (load()) return ArtifactSource::Cache;
    Heartbeat beat(lock, options.heartbeat_seconds);
    build();
    return ArtifactSource::Built;
}

}  // namespace tracevol
