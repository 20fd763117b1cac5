#pragma once
/// \file
/// Cooperative cancellation of long runs (a million-step propagation, a Monte Carlo ensemble).
///
/// The command-line tool's SIGINT handler calls RequestCancellation(); long loops in the library
/// poll CancellationRequested() every few thousand steps and stop cleanly (a status saying so,
/// no partial result file). Async-signal-safe: a lock-free std::atomic<bool>.

#include <atomic>

namespace covprop {

namespace internal {
inline std::atomic<bool>& CancellationFlag() {
  static std::atomic<bool> flag{false};
  return flag;
}
}  // namespace internal

/// Asks every running loop to stop at its next check (safe to call from a signal handler).
inline void RequestCancellation() { internal::CancellationFlag().store(true, std::memory_order_relaxed); }
/// Clears the request (before a new run; tests).
inline void ResetCancellation() { internal::CancellationFlag().store(false, std::memory_order_relaxed); }
/// True once RequestCancellation() was called and not reset.
inline bool CancellationRequested() {
  return internal::CancellationFlag().load(std::memory_order_relaxed);
}

static_assert(std::atomic<bool>::is_always_lock_free, "signal-safe cancellation needs a lock-free flag");

}  // namespace covprop
