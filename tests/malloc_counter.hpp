#pragma once
// Counts heap allocations of the whole process, for steady-state "allocates nothing" tests.
// Include it in exactly one source file of a test executable, after every other include (system
// headers such as Eigen's mm_malloc.h redeclare these functions).
//
// Ordinary builds: it defines malloc and friends, which glibc then resolves every allocation of the
// process to (the library's, OpenCV's, libstdc++'s operator new), forwarding to glibc's own
// __libc_* entry points. Sanitizer builds (tests/sanitizer_build.hpp): ASan and TSan own malloc (a
// second definition would bypass their allocator, and their shadow memory with it), so the counter
// registers a malloc hook with the sanitizer's allocator instead
// (__sanitizer_install_malloc_and_free_hooks), which sees the same allocations: every malloc,
// calloc, realloc, aligned allocation and operator new of the process.
#include "sanitizer_build.hpp"

#include <malloc.h>

#include <atomic>
#include <cstddef>

namespace trav::test {

inline std::atomic<bool> g_counting{false};
inline std::atomic<long> g_allocations{0};

inline void count_allocation() {
  if (g_counting.load(std::memory_order_relaxed))
    g_allocations.fetch_add(1, std::memory_order_relaxed);
}

/// Counts allocations from construction to destruction (or to count()).
class CountAllocations {
 public:
  CountAllocations() {
    g_allocations = 0;
    g_counting = true;
  }
  ~CountAllocations() { g_counting = false; }
  CountAllocations(const CountAllocations&) = delete;
  CountAllocations& operator=(const CountAllocations&) = delete;
  long count() const { return g_allocations.load(); }
};

}  // namespace trav::test

#if defined(TRAV_TEST_ASAN) || defined(TRAV_TEST_TSAN)
extern "C" int __sanitizer_install_malloc_and_free_hooks(void (*malloc_hook)(const volatile void*,
                                                                             size_t),
                                                         void (*free_hook)(const volatile void*));
namespace trav::test {
inline void sanitizer_malloc_hook(const volatile void*, size_t) { count_allocation(); }
inline void sanitizer_free_hook(const volatile void*) {}
// Registered before main(), as the sanitizers ask. Without the hook every allocation test would
// pass vacuously: Allocation.InterposerCountsAllocations fails then.
inline const int g_hook_installed =
    __sanitizer_install_malloc_and_free_hooks(sanitizer_malloc_hook, sanitizer_free_hook);
}  // namespace trav::test
#else
extern "C" {
void* __libc_malloc(size_t);
void* __libc_calloc(size_t, size_t);
void* __libc_realloc(void*, size_t);
void* __libc_memalign(size_t, size_t);
}
extern "C" {
void* malloc(size_t n) {
  trav::test::count_allocation();
  return __libc_malloc(n);
}
void* calloc(size_t n, size_t m) {
  trav::test::count_allocation();
  return __libc_calloc(n, m);
}
void* realloc(void* p, size_t n) {
  trav::test::count_allocation();
  return __libc_realloc(p, n);
}
void* memalign(size_t a, size_t n) {
  trav::test::count_allocation();
  return __libc_memalign(a, n);
}
void* aligned_alloc(size_t a, size_t n) {
  trav::test::count_allocation();
  return __libc_memalign(a, n);
}
int posix_memalign(void** out, size_t a, size_t n) {
  trav::test::count_allocation();
  void* p = __libc_memalign(a, n);
  if (p == nullptr) return 12;  // ENOMEM
  *out = p;
  return 0;
}
}
#endif
