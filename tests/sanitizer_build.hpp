#pragma once
// What kind of build the tests run in, from the compiler's own macros (GCC defines
// __SANITIZE_ADDRESS__ / __SANITIZE_THREAD__, clang answers __has_feature): the `sanitize` preset
// (ASan + UBSan) and the `tsan` preset, scripts/run-sanitizers.sh.
//
// Sanitizers make every memory access several times slower (ASan ~2-3x, TSan ~5-15x, more on a
// loaded 2-core machine), so a test that bounds wall-clock time of a live run (a latency, a watchdog
// reaction, a frame rate) cannot hold its release-build bound there. Such a test scales its bound by
// kWallClockScale and says so; every other assertion (what is detected, what is dropped, which error)
// is the same in every build.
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
inline constexpr double kWallClockScale = 10.0;
inline constexpr const char* kSanitizerName = "ThreadSanitizer";
#elif defined(TRAV_TEST_ASAN)
inline constexpr bool kSanitizerBuild = true;
inline constexpr double kWallClockScale = 4.0;
inline constexpr const char* kSanitizerName = "AddressSanitizer";
#else
inline constexpr bool kSanitizerBuild = false;
inline constexpr double kWallClockScale = 1.0;
inline constexpr const char* kSanitizerName = "none";
#endif

/// A wall-clock bound of a live run (ms) in this build: the release-build bound times
/// kWallClockScale. Use it only for bounds on elapsed real time, never for counts or verdicts.
inline constexpr double wall_clock_ms(double release_bound_ms) {
  return release_bound_ms * kWallClockScale;
}

}  // namespace trav::test
