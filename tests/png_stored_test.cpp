// io::encode_png_stored (the recorder's level-0 PNG writer): every supported type and the sizes
// that cross its block boundaries decode bit-identically with libpng (cv::imdecode checks the
// CRC-32 of every chunk and zlib the Adler-32 of the stream), and its buffers are reused.

#include "io/png_stored.hpp"

#include <cstdint>
#include <stdexcept>
#include <vector>

#include <gtest/gtest.h>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>

namespace {

using trav::io::encode_png_stored;

cv::Mat random_image(int rows, int cols, int type, std::uint64_t seed) {
  cv::Mat m(rows, cols, type);
  cv::RNG rng(seed);
  if (CV_MAT_DEPTH(type) == CV_16U) {
    rng.fill(m, cv::RNG::UNIFORM, 0, 65536);
  } else {
    rng.fill(m, cv::RNG::UNIFORM, 0, 256);
  }
  return m;
}

bool identical(const cv::Mat& a, const cv::Mat& b) {
  if (a.size() != b.size() || a.type() != b.type()) return false;
  cv::Mat diff;
  cv::compare(a.reshape(1), b.reshape(1), diff, cv::CMP_NE);
  return cv::countNonZero(diff) == 0;
}

TEST(PngStored, EveryTypeAndSizeDecodesBitIdenticallyWithLibpng) {
  // 1x1; a frame (640x480 BGR: 921 920 bytes of scanlines, 15 stored blocks); one row longer than
  // a stored block (30000 BGR pixels = 90 001 bytes); 8-bit scanlines that end exactly on the
  // first block's end (5 rows of 1 + 13106 bytes = 65535); odd widths and heights.
  const std::vector<cv::Size> sizes = {{1, 1}, {640, 480}, {30000, 2}, {13106, 5}, {7, 3}, {3, 7}};
  std::vector<std::uint8_t> out, scratch;
  std::uint64_t seed = 1;
  for (const int type : {CV_8UC1, CV_8UC3, CV_16UC1}) {
    for (const cv::Size& s : sizes) {
      const cv::Mat img = random_image(s.height, s.width, type, seed++);
      encode_png_stored(img, out, scratch);
      const cv::Mat back = cv::imdecode(out, cv::IMREAD_UNCHANGED);
      EXPECT_TRUE(identical(back, img)) << "type " << type << ", " << s.width << "x" << s.height;
    }
  }
}

TEST(PngStored, ChannelOrderAndByteOrderAreThoseOfAPng) {
  // A BGR pixel (255, 0, 10) is stored as RGB (10, 0, 255); a 16-bit 0x1234 as 0x12 0x34.
  cv::Mat bgr(1, 1, CV_8UC3, cv::Scalar(255, 0, 10));
  std::vector<std::uint8_t> out, scratch;
  encode_png_stored(bgr, out, scratch);
  // Signature 8 + IHDR 25 + IDAT length/type 8 + zlib header 2 + block header 5 + filter byte 1.
  ASSERT_GE(out.size(), 8u + 25 + 8 + 2 + 5 + 1 + 3);
  const std::size_t px = 8 + 25 + 8 + 2 + 5 + 1;
  EXPECT_EQ(out[px], 10);
  EXPECT_EQ(out[px + 1], 0);
  EXPECT_EQ(out[px + 2], 255);
  EXPECT_EQ(out[8 + 8 + 8], 8);  // bit depth
  EXPECT_EQ(out[8 + 8 + 9], 2);  // colour type: truecolour

  cv::Mat d(1, 1, CV_16UC1, cv::Scalar(0x1234));
  encode_png_stored(d, out, scratch);
  EXPECT_EQ(out[px], 0x12);
  EXPECT_EQ(out[px + 1], 0x34);
  EXPECT_EQ(out[8 + 8 + 8], 16);
  EXPECT_EQ(out[8 + 8 + 9], 0);  // greyscale
}

TEST(PngStored, DecodesLikeLibpngsOwnLevelZeroOutput) {
  // A second, independent writer: what libpng writes at level 0 and what we write decode alike.
  const cv::Mat img = random_image(120, 160, CV_8UC3, 42);
  std::vector<std::uint8_t> ours, scratch, theirs;
  encode_png_stored(img, ours, scratch);
  ASSERT_TRUE(cv::imencode(".png", img, theirs, {cv::IMWRITE_PNG_COMPRESSION, 0}));
  EXPECT_TRUE(identical(cv::imdecode(ours, cv::IMREAD_UNCHANGED),
                        cv::imdecode(theirs, cv::IMREAD_UNCHANGED)));
}

TEST(PngStored, ACorruptedByteIsCaughtByTheReader) {
  // The checksums are real: one flipped pixel byte fails libpng's IDAT CRC (or zlib's Adler-32).
  const cv::Mat img = random_image(16, 16, CV_8UC1, 7);
  std::vector<std::uint8_t> out, scratch;
  encode_png_stored(img, out, scratch);
  out[8 + 25 + 8 + 2 + 5 + 1 + 40] ^= 0x01;
  cv::Mat back;
  try {
    back = cv::imdecode(out, cv::IMREAD_UNCHANGED);
  } catch (const cv::Exception&) {
  }
  EXPECT_TRUE(back.empty()) << "libpng accepted a corrupted IDAT";
}

TEST(PngStored, ReusesItsBuffersForFramesOfTheSameSize) {
  const cv::Mat a = random_image(480, 640, CV_8UC3, 1);
  const cv::Mat b = random_image(480, 640, CV_8UC3, 2);
  std::vector<std::uint8_t> out, scratch;
  encode_png_stored(a, out, scratch);
  const std::uint8_t* out_data = out.data();
  const std::uint8_t* scratch_data = scratch.data();
  encode_png_stored(b, out, scratch);
  EXPECT_EQ(out.data(), out_data);
  EXPECT_EQ(scratch.data(), scratch_data);
  EXPECT_TRUE(identical(cv::imdecode(out, cv::IMREAD_UNCHANGED), b));
}

TEST(PngStored, RefusesWhatItCannotWrite) {
  std::vector<std::uint8_t> out, scratch;
  EXPECT_THROW(encode_png_stored(cv::Mat(), out, scratch), std::invalid_argument);
  EXPECT_THROW(encode_png_stored(cv::Mat(4, 4, CV_32FC1, cv::Scalar(1)), out, scratch),
               std::invalid_argument);
  EXPECT_THROW(encode_png_stored(cv::Mat(4, 4, CV_8UC4, cv::Scalar(1)), out, scratch),
               std::invalid_argument);
  EXPECT_FALSE(trav::io::png_stored_supports(cv::Mat(4, 4, CV_8UC2)));
  EXPECT_TRUE(trav::io::png_stored_supports(cv::Mat(4, 4, CV_16UC1)));
}

}  // namespace
