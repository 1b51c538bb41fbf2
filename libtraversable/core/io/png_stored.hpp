// PNG encoding without compression, for the recorder at png_compression = 0 (the live default).
//
// Hand-written rather than cv::imencode(..., {IMWRITE_PNG_COMPRESSION, 0}): OpenCV 4.6 (Debian 12)
// gives no control over libpng's row filters, and with them libpng still tries every filter on
// every row and scores it, although stored deflate blocks gain nothing from filtering: 8-13 ms of
// CPU for a 640x480 colour frame where this writer needs ~1 ms (bench/recording_bench,
// BM_PngEncode). The output is a standard PNG (filter 0 on every row, zlib stored blocks, CRC-32
// and Adler-32 checksums) that libpng and every other reader decode bit-identically
// (tests/png_stored_test.cpp).
#pragma once

#include <cstdint>
#include <vector>

#include <opencv2/core/mat.hpp>

namespace trav::io {

/// True for the image types encode_png_stored writes: CV_8UC1 (grey), CV_8UC3 (BGR, written as
/// RGB), CV_16UC1 (grey, 16 bits).
bool png_stored_supports(const cv::Mat& image);

/// Encodes `image` (one of the types above, non-empty) as a PNG into `out`; `scratch` holds the
/// scanlines between calls. Both keep their capacity, so a frame of the same size allocates
/// nothing. Throws std::invalid_argument for an unsupported type or an empty image.
void encode_png_stored(const cv::Mat& image, std::vector<std::uint8_t>& out,
                       std::vector<std::uint8_t>& scratch);

}  // namespace trav::io
