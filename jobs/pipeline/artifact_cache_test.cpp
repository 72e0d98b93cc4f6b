// The artifact cache's lock under several processes at once (fork): one builder, every other
// process reads the whole artifact; a dead builder's lock is broken; a live one is waited for.
#include "jobs/pipeline/artifact_cache.h"

#include <fcntl.h>
#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <thread>

#include "core/io/atomic_file.h"
#include "core/testing/scratch_dir.h"

namespace tracevol {
namespace {

namespace fs = std::filesystem;

fs::path temp_dir(const std::string& name) {
    const fs::path d = fs::temp_directory_path() /
                       ("tracevol_cache_test_" + name + "_" + std::to_string(::getpid()));
    fs::remove_all(d);
    fs::create_directories(d);
    test_support::remove_if_the_test_passes(d);
    return d;
}

// 4 MiB of a pattern: a torn read shows as a short or wrong file.
std::string payload() {
    std::string s(4 << 20, '\0');
    for (std::size_t i = 0; i < s.size(); ++i) s[i] = char(i * 131 % 251);
    return s;
}

bool load_whole(const fs::path& p) {
    std::ifstream in(p, std::ios::binary);
    if (!in) return false;
    std::ostringstream s;
    s << in.rdbuf();
    if (s.str() != payload()) throw std::runtime_error("torn or wrong artifact");
    return true;
}

// One byte appended per build (O_APPEND: each write lands whole).
void count_build(const fs::path& counter) {
    const int fd = ::open(counter.c_str(), O_WRONLY | O_CREAT | O_APPEND, 0644);
    (void)!::write(fd, "b", 1);
    ::close(fd);
}

std::size_t builds(const fs::path& counter) {
    std::error_code ec;
    const auto n = fs::file_size(counter, ec);
    return ec ? 0 : std::size_t(n);
}

// In a child: 10 built, 11 read from the cache, 1 an exception.
int child(const fs::path& dir, double build_seconds, const ArtifactLockOptions& o) {
    try {
        const fs::path a = dir / "artifact.bin";
        const ArtifactSource s = load_or_build(
            a.string(), [&] { return load_whole(a); },
            [&] {
                count_build(dir / "builds");
                std::this_thread::sleep_for(std::chrono::duration<double>(build_seconds));
                write_file_atomically(a.string(), [](std::ostream& out) { out << payload(); });
            },
            {}, o);
        return s == ArtifactSource::Built ? 10 : 11;
    } catch (...) {
        return 1;
    }
}

std::vector<int> run_children(int n, const fs::path& dir, double build_seconds,
                              const ArtifactLockOptions& o = {}) {
    std::vector<pid_t> pids;
    for (int i = 0; i < n; ++i) {
        const pid_t pid = ::fork();
        if (pid == 0) ::_exit(child(dir, build_seconds, o));
        pids.push_back(pid);
    }
    std::vector<int> codes;
    for (pid_t p : pids) {
        int st = 0;
        ::waitpid(p, &st, 0);
        codes.push_back(WIFEXITED(st) ? WEXITSTATUS(st) : -1);
    }
    return codes;
}

TEST(ArtifactCache, SixProcessesAtOnceBuildOnceAndAllReadTheWholeArtifact) {
    const fs::path dir = temp_dir("six");
    const std::vector<int> codes = run_children(6, dir, 0.3);
    EXPECT_EQ(std::count(codes.begin(), codes.end(), 10), 1);
    EXPECT_EQ(std::count(codes.begin(), codes.end(), 11), 5);
    EXPECT_EQ(builds(dir / "builds"), 1u);
    EXPECT_FALSE(fs::exists(artifact_lock_path((dir / "artifact.bin").string())));
    fs::remove_all(dir);
}

TEST(ArtifactCache, ALiveBuilderSlowerThanTheStaleRuleIsWaitedFor) {
    // The build takes 1 s, five times stale_seconds: only its heartbeat keeps the lock alive.
    const fs::path dir = temp_dir("live");
    ArtifactLockOptions o;
    o.heartbeat_seconds = 0.05;
    o.stale_seconds = 0.2;
    const std::vector<int> codes = run_children(3, dir, 1.0, o);
    EXPECT_EQ(std::count(codes.begin(), codes.end(), 10), 1);
    EXPECT_EQ(builds(dir / "builds"), 1u);
    fs::remove_all(dir);
}

TEST(ArtifactCache, ADeadBuildersLockIsBrokenAfterTheStaleTime) {
    const fs::path dir = temp_dir("dead");
    const std::string lock = artifact_lock_path((dir / "artifact.bin").string());
    std::ofstream(lock) << "elsewhere 1 1\n";  // nobody touches it
    ArtifactLockOptions o;
    o.stale_seconds = 0.3;
    const auto t0 = std::chrono::steady_clock::now();
    EXPECT_EQ(child(dir, 0, o), 10);
    const double waited =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    EXPECT_GE(waited, 0.3);
    EXPECT_LT(waited, 5.0);
    EXPECT_FALSE(fs::exists(lock));
    fs::remove_all(dir);
}

TEST(ArtifactCache, AFailedBuildReleasesTheLockAndTheNextCallBuilds) {
    const fs::path dir = temp_dir("fail");
    const std::string a = (dir / "artifact.bin").string();
    EXPECT_THROW(load_or_build(
                     a, [] { return false; }, [] { throw std::runtime_error("build failed"); }),
                 std::runtime_error);
    EXPECT_FALSE(fs::exists(artifact_lock_path(a)));
    EXPECT_EQ(child(dir, 0, {}), 10);
    EXPECT_EQ(child(dir, 0, {}), 11);
    fs::remove_all(dir);
}

TEST(AtomicFile, OnlyADeadWritersTemporaryOfThisHostIsAbandoned) {
    const fs::path dir = temp_dir("tmp");
    std::string mine, named;
    write_named_file_atomically((dir / "f.png").string(), [&](const std::string& tmp) {
        mine = tmp;
        std::ofstream(tmp) << "x";
        // Its writer (this process) lives: not abandoned while it writes.
        EXPECT_FALSE(is_abandoned_temporary(tmp));
    });
    // The same name with a pid that does not exist (beyond pid_max) is.
    const std::string n = fs::path(mine).filename().string();
    const std::size_t at = n.find(".tmp-"), d1 = n.find('-', at + 5), d2 = n.find('-', d1 + 1);
    named = (dir / (n.substr(0, d1 + 1) + "99999999" + n.substr(d2))).string();
    std::ofstream(named) << "x";
    EXPECT_TRUE(is_abandoned_temporary(named));
    // Another host's, fresh: its writer may live there.
    const std::string other = (dir / ".f.tmp-otherhost-99999999-0.png").string();
    std::ofstream(other) << "x";
    EXPECT_FALSE(is_abandoned_temporary(other));
    EXPECT_FALSE(is_abandoned_temporary((dir / "f.png").string()));
    fs::remove_all(dir);
}

}  // namespace
}  // namespace tracevol
