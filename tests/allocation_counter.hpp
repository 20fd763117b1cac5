#pragma once
// Counts heap allocations of a test executable while g_counting is set: operator new and, where
// the C library allows it (glibc, no sanitizer), malloc/calloc/realloc themselves, which is what
// Eigen's aligned_malloc calls (an operator new hook alone would not see Eigen temporaries).
// Include in exactly one translation unit per test executable (each tests/test_*.cpp is one).

#include <atomic>
#include <cstddef>
#include <cstdlib>
#include <new>

namespace covprop::test {
inline std::atomic<long> g_allocations{0};
inline std::atomic<bool> g_counting{false};
inline void CountAllocation() {
  if (g_counting.load(std::memory_order_relaxed)) g_allocations.fetch_add(1);
}
/// Heap allocations made (by any thread) while f() runs.
template <class F>
long AllocationsDuring(F&& f) {
  g_allocations = 0;
  g_counting = true;
  f();
  g_counting = false;
  return g_allocations.load();
}
}  // namespace covprop::test

#if defined(__SANITIZE_ADDRESS__)
#define COVPROP_TEST_MALLOC_HOOK 0
#elif defined(__has_feature)
#if __has_feature(address_sanitizer)
#define COVPROP_TEST_MALLOC_HOOK 0
#endif
#endif
#ifndef COVPROP_TEST_MALLOC_HOOK
#if defined(__GLIBC__)
#define COVPROP_TEST_MALLOC_HOOK 1
#else
#define COVPROP_TEST_MALLOC_HOOK 0
#endif
#endif

#if COVPROP_TEST_MALLOC_HOOK
// glibc exports its allocator under these names; the executable's malloc interposes the
// library's (free stays glibc's: the memory comes from the same allocator).
extern "C" void* __libc_malloc(std::size_t);
extern "C" void* __libc_calloc(std::size_t, std::size_t);
extern "C" void* __libc_realloc(void*, std::size_t);
extern "C" void* malloc(std::size_t size) {
  covprop::test::CountAllocation();
  return __libc_malloc(size);
}
extern "C" void* calloc(std::size_t n, std::size_t size) {
  covprop::test::CountAllocation();
  return __libc_calloc(n, size);
}
extern "C" void* realloc(void* p, std::size_t size) {
  covprop::test::CountAllocation();
  return __libc_realloc(p, size);
}
// operator new calls malloc: counted there.
#else
void* operator new(std::size_t size) {
  covprop::test::CountAllocation();
  if (void* p = std::malloc(size == 0 ? 1 : size)) return p;
  throw std::bad_alloc();
}
void* operator new[](std::size_t size) { return operator new(size); }
void operator delete(void* p) noexcept { std::free(p); }
void operator delete[](void* p) noexcept { std::free(p); }
void operator delete(void* p, std::size_t) noexcept { std::free(p); }
void operator delete[](void* p, std::size_t) noexcept { std::free(p); }
#endif
