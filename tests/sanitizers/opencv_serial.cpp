// Linked into every test executable of the `tsan` preset (tests/CMakeLists.txt): OpenCV runs
// cv::parallel_for_ on the calling thread, because its oneTBB workers are not instrumented and
// ThreadSanitizer would report each parallel OpenCV call as a race (tests/sanitizers/tsan.supp).
#include <opencv2/core.hpp>

namespace {
const bool g_opencv_serial = (cv::setNumThreads(0), true);
}  // namespace
