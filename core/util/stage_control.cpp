#include "core/util/stage_control.h"

#include <algorithm>
#include <cstdio>

#include "core/util/error.h"

namespace tracevol {

bool MemoryBudget::try_charge(std::uint64_t bytes) noexcept {
    std::uint64_t used = used_.load(std::memory_order_relaxed);
    for (;;) {
        if (bytes > limit_ || used > limit_ - bytes) {
            std::uint64_t none = 0;
            if (refused_.compare_exchange_strong(none, bytes, std::memory_order_relaxed))
                held_when_refused_.store(used, std::memory_order_relaxed);
            return false;
        }
        if (used_.compare_exchange_weak(used, used + bytes, std::memory_order_relaxed)) break;
    }
    const std::uint64_t now = used + bytes;
    for (std::atomic<std::uint64_t>* p : {&peak_, &peak_all_}) {
        std::uint64_t peak = p->load(std::memory_order_relaxed);
        while (now > peak && !p->compare_exchange_weak(peak, now, std::memory_order_relaxed)) {
        }
    }
    return true;
}

void MemoryBudget::charge(const std::string& what, std::uint64_t bytes) {
    if (!try_charge(bytes)) throw Error(ErrorKind::LimitExceeded, what, overrun_message(bytes));
}

void MemoryBudget::release(std::uint64_t bytes) noexcept {
    std::uint64_t used = used_.load(std::memory_order_relaxed);
    while (!used_.compare_exchange_weak(used, used >= bytes ? used - bytes : 0,
                                        std::memory_order_relaxed)) {
    }
}

std::string MemoryBudget::overrun_message(std::uint64_t bytes) const {
    std::uint64_t wanted = refused_.load(std::memory_order_relaxed);
    std::uint64_t held = held_when_refused_.load(std::memory_order_relaxed);
    if (wanted == 0) {
        wanted = bytes;
        held = used();
    }
    return "needs " + mib_string(wanted) + " more while the job holds " + mib_string(held) +
           ", over the job's memory limit of " + mib_string(limit_);
}

HeldCharge& HeldCharge::operator=(HeldCharge&& other) noexcept {
    if (this != &other) {
        release(bytes_);
        budget_ = other.budget_;
        bytes_ = std::exchange(other.bytes_, 0);
    }
    return *this;
}

void HeldCharge::charge(const std::string& what, std::uint64_t bytes) {
    if (budget_ != nullptr) budget_->charge(what, bytes);
    bytes_ += bytes;
}

void HeldCharge::release(std::uint64_t bytes) noexcept {
    bytes = std::min(bytes, bytes_);
    if (budget_ != nullptr) budget_->release(bytes);
    bytes_ -= bytes;
}

void StageControl::throw_if_cancelled(const std::string& where) const {
    if (cancelled()) throw Error(ErrorKind::Cancelled, where, "cancelled");
}

void throw_if_stopped(StageStatus status, const std::string& where, const StageControl& control) {
    switch (status) {
        case StageStatus::Done:
            return;
        case StageStatus::Cancelled:
            throw Error(ErrorKind::Cancelled, where, "cancelled");
        case StageStatus::OverBudget:
            throw Error(ErrorKind::LimitExceeded, where,
                        control.budget ? control.budget->overrun_message()
                                       : std::string("over the memory budget"));
    }
}

std::string mib_string(std::uint64_t bytes) {
    char b[48];
    std::snprintf(b, sizeof b, "%.2f MiB", double(bytes) / double(1 << 20));
    return b;
}

}  // namespace tracevol
