// What a long stage checks while it runs: a flag another thread sets to cancel it, and the
// job's MemoryBudget, which the stage charges as its data grows, so that a cancelled job stops
// within a fraction of a second and one whose memory estimate was too low stops at its limit
// instead of running away. Hot loops poll a StageControl and return a StageStatus; the
// function around them turns a stop into an Error once. Depends on core/util/error.h.
#pragma once

#include <atomic>
#include <cstdint>
#include <string>
#include <utility>

namespace tracevol {

enum class StageStatus { Done, Cancelled, OverBudget };

// Bytes one job may hold, charged by its stages (from any thread) for what they allocate and
// released for what they free. A charge that would pass the limit is refused and remembered,
// so the error can say what was asked for.
class MemoryBudget {
public:
    explicit MemoryBudget(std::uint64_t limit) : limit_(limit) {}
    MemoryBudget(const MemoryBudget&) = delete;
    MemoryBudget& operator=(const MemoryBudget&) = delete;

    // Adds `bytes` unless the total would pass the limit; false (nothing added) then.
    bool try_charge(std::uint64_t bytes) noexcept;
    // try_charge, or Error(LimitExceeded, what) naming the amounts.
    void charge(const std::string& what, std::uint64_t bytes);
    void release(std::uint64_t bytes) noexcept;

    std::uint64_t limit() const noexcept { return limit_; }
    std::uint64_t used() const noexcept { return used_.load(std::memory_order_relaxed); }
    // The most held since the last reset_peak() (a stage's own peak), and since construction.
    std::uint64_t peak() const noexcept { return peak_.load(std::memory_order_relaxed); }
    std::uint64_t peak_since_start() const noexcept {
        return peak_all_.load(std::memory_order_relaxed);
    }
    void reset_peak() noexcept { peak_.store(used(), std::memory_order_relaxed); }

    // "needs X MiB more while holding Y MiB, over the job's memory limit of Z MiB" for the
    // first refused charge (or `bytes` if none was refused).
    std::string overrun_message(std::uint64_t bytes = 0) const;

private:
    std::uint64_t limit_;
    std::atomic<std::uint64_t> used_{0}, peak_{0}, peak_all_{0};
    std::atomic<std::uint64_t> refused_{0}, held_when_refused_{0};
};

struct StageControl {
    const std::atomic<bool>* cancel = nullptr;  // set by another thread: stop soon
    MemoryBudget* budget = nullptr;             // null: no accounting

    bool cancelled() const noexcept {
        return cancel != nullptr && cancel->load(std::memory_order_relaxed);
    }
    bool try_charge(std::uint64_t bytes) const noexcept {
        return budget == nullptr || budget->try_charge(bytes);
    }
    void charge(const std::string& what, std::uint64_t bytes) const {
        if (budget != nullptr) budget->charge(what, bytes);
    }
    void release(std::uint64_t bytes) const noexcept {
        if (budget != nullptr) budget->release(bytes);
    }
    // Throws Error(Cancelled, where) if the flag is set.
    void throw_if_cancelled(const std::string& where) const;
};

// Bytes charged for as long as this object lives: a member of whatever holds the memory (it
// moves with its owner), or a stage's scratch.
class HeldCharge {
public:
    HeldCharge() = default;
    explicit HeldCharge(const StageControl& control) : budget_(control.budget) {}
    HeldCharge(HeldCharge&& other) noexcept
        : budget_(other.budget_), bytes_(std::exchange(other.bytes_, 0)) {}
    HeldCharge& operator=(HeldCharge&& other) noexcept;
    ~HeldCharge() { release(bytes_); }

    // Error(LimitExceeded, what) when the budget refuses.
    void charge(const std::string& what, std::uint64_t bytes);
    void release(std::uint64_t bytes) noexcept;
    std::uint64_t bytes() const noexcept { return bytes_; }

private:
    MemoryBudget* budget_ = nullptr;
    std::uint64_t bytes_ = 0;
};

// Does nothing for Done; throws Error(Cancelled, where) or Error(LimitExceeded, where) with the
// budget's amounts.
void throw_if_stopped(StageStatus status, const std::string& where, const StageControl& control);

// "12.50 MiB"
std::string mib_string(std::uint64_t bytes);

}  // namespace tracevol
