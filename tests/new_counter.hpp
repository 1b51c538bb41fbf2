#pragma once
// Counts every C++ allocation (operator new) of the test process, so an audio test can show that
// update(), update_hazards() and render() make none in steady state. FluidSynth and OpenAL Soft are
// C libraries with their own allocators (bench/audio_renderer_bench.cpp reports page faults for the
// whole path). Include it in exactly one source file of a test executable: it replaces the global
// operator new and delete. (tests/malloc_counter.hpp counts malloc itself, for the core's tests.)
#include <atomic>
#include <cstdlib>
#include <new>

// GCC cannot see that the replaced operator new below pairs with the replaced delete (malloc/free).
#pragma GCC diagnostic ignored "-Wmismatched-new-delete"
static std::atomic<long> g_allocations{0};
void* operator new(std::size_t n) {
  g_allocations.fetch_add(1, std::memory_order_relaxed);
  if (void* p = std::malloc(n == 0 ? 1 : n)) return p;
  throw std::bad_alloc();
}
void operator delete(void* p) noexcept { std::free(p); }
void operator delete(void* p, std::size_t) noexcept { std::free(p); }
