#pragma once
// What kind of build the tests run in, from the compiler's own macros (GCC defines
// __SANITIZE_ADDRESS__ / __SANITIZE_THREAD__, clang answers __has_feature) or, where the tests' own
// code is not instrumented but linked with a sanitizer's runtime (the `sanitize` preset's
// TRAV_SANITIZE_TEST_CODE OFF, tests/CMakeLists.txt), from the TRAV_TEST_ASAN / TRAV_TEST_TSAN it
// defines: the `sanitize` preset (ASan + UBSan) and the `tsan` preset, scripts/run-sanitizers.sh.
//
// Sanitizers make the pipeline several times slower: under ASan + UBSan a live-run frame takes
// ~80 ms of CPU (release: ~11-17 ms), so a 30 fps live run cannot be served in real time and its
// real-time assertions (latency bounds, frames processed per second, watchdog reaction in ms,
// frames judged after a fault) cannot hold in any form. A live-run test therefore runs its whole
// scenario in every build -- the sanitizers judge the threads, queues and fault paths it exercises,
// and any report fails the test -- and in a sanitizer build stops before its real-time assertions
// with TRAV_SKIP_REAL_TIME_ASSERTIONS_UNDER_SANITIZERS() (reported as skipped, with the reason).
// The release build (`ctest --preset release`) keeps every real-time assertion.
#include <gtest/gtest.h>

#if defined(__SANITIZE_ADDRESS__)
#define TRAV_TEST_ASAN 1
#endif
#if defined(__SANITIZE_THREAD__)
#define TRAV_TEST_TSAN 1
#endif
#if defined(__has_feature)
#if __has_feature(address_sanitizer)
#define TRAV_TEST_ASAN 1
#endif
#if __has_feature(thread_sanitizer)
#define TRAV_TEST_TSAN 1
#endif
#endif

namespace trav::test {

#if defined(TRAV_TEST_TSAN)
inline constexpr bool kSanitizerBuild = true;
inline constexpr const char* kSanitizerName = "ThreadSanitizer";
#elif defined(TRAV_TEST_ASAN)
inline constexpr bool kSanitizerBuild = true;
inline constexpr const char* kSanitizerName = "AddressSanitizer";
#else
inline constexpr bool kSanitizerBuild = false;
inline constexpr const char* kSanitizerName = "none";
#endif

// Frames for a test that measures figures over a rendered sequence: all of them in a release build
// (the figures the docs quote and the assertions hold to), the first `sanitizer_frames` in a
// sanitizer build, which runs the same code on every frame at ~10x the cost and judges memory and
// undefined behaviour, not the figures (the assertions still apply, to the shorter sequence).
constexpr int frames_for_build(int release_frames, int sanitizer_frames) {
  return kSanitizerBuild ? sanitizer_frames : release_frames;
}

}  // namespace trav::test

// In a test body, after a live run and before its real-time assertions (see the top of this file).
#define TRAV_SKIP_REAL_TIME_ASSERTIONS_UNDER_SANITIZERS()                                   \
  do {                                                                                      \
    if (::trav::test::kSanitizerBuild)                                                      \
      GTEST_SKIP()                                                                          \
          << "the run passed under " << ::trav::test::kSanitizerName                        \
          << "; its real-time assertions need a release build (tests/sanitizer_build.hpp)"; \
  } while (false)
