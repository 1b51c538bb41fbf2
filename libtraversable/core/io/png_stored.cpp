#include "io/png_stored.hpp"

#include <array>
#include <cstring>
#include <stdexcept>

namespace trav::io {
namespace {

// The 16-bit byte swap below reads cv::Mat's samples in the host's order.
static_assert(__BYTE_ORDER__ == __ORDER_LITTLE_ENDIAN__, "encode_png_stored assumes little-endian");

// CRC-32 of PNG (ISO 3309 / ITU-T V.42, reflected polynomial 0xEDB88320), slicing by 8: eight
// 256-entry tables let the loop fold 8 bytes per step (~4x a byte-wise table here). Tables are
// computed at compile time: no global state to initialise.
struct CrcTables {
  std::array<std::array<std::uint32_t, 256>, 8> t{};
  constexpr CrcTables() {
    for (std::uint32_t n = 0; n < 256; ++n) {
      std::uint32_t c = n;
      for (int k = 0; k < 8; ++k) c = (c & 1u) ? 0xEDB88320u ^ (c >> 1) : c >> 1;
      t[0][n] = c;
    }
    for (std::uint32_t n = 0; n < 256; ++n) {
      for (std::size_t s = 1; s < 8; ++s) t[s][n] = (t[s - 1][n] >> 8) ^ t[0][t[s - 1][n] & 0xFFu];
    }
  }
};
constexpr CrcTables kCrc{};

std::uint32_t crc32_update(std::uint32_t crc, const std::uint8_t* p, std::size_t n) {
  std::uint32_t c = ~crc;
  while (n >= 8) {
    const std::uint32_t lo = c ^ (static_cast<std::uint32_t>(p[0]) | (std::uint32_t{p[1]} << 8) |
                                  (std::uint32_t{p[2]} << 16) | (std::uint32_t{p[3]} << 24));
    c = kCrc.t[7][lo & 0xFFu] ^ kCrc.t[6][(lo >> 8) & 0xFFu] ^ kCrc.t[5][(lo >> 16) & 0xFFu] ^
        kCrc.t[4][lo >> 24] ^ kCrc.t[3][p[4]] ^ kCrc.t[2][p[5]] ^ kCrc.t[1][p[6]] ^ kCrc.t[0][p[7]];
    p += 8;
    n -= 8;
  }
  while (n-- != 0) c = kCrc.t[0][(c ^ *p++) & 0xFFu] ^ (c >> 8);
  return ~c;
}

// Adler-32 of zlib (RFC 1950): the modulo is taken every 5552 bytes, the most that cannot overflow
// 32 bits.
std::uint32_t adler32_update(std::uint32_t adler, const std::uint8_t* p, std::size_t n) {
  constexpr std::uint32_t kMod = 65521;
  std::uint32_t a = adler & 0xFFFFu, b = adler >> 16;
  while (n != 0) {
    std::size_t k = n < 5552 ? n : 5552;
    n -= k;
    while (k-- != 0) {
      a += *p++;
      b += a;
    }
    a %= kMod;
    b %= kMod;
  }
  return (b << 16) | a;
}

void put_be32(std::uint8_t* p, std::uint32_t v) {
  p[0] = static_cast<std::uint8_t>(v >> 24);
  p[1] = static_cast<std::uint8_t>(v >> 16);
  p[2] = static_cast<std::uint8_t>(v >> 8);
  p[3] = static_cast<std::uint8_t>(v);
}

// Appends a chunk: length, type, data, CRC over type and data.
void put_chunk(std::vector<std::uint8_t>& out, const char* type, const std::uint8_t* data,
               std::size_t n) {
  const std::size_t at = out.size();
  out.resize(at + 12 + n);
  std::uint8_t* p = out.data() + at;
  put_be32(p, static_cast<std::uint32_t>(n));
  std::memcpy(p + 4, type, 4);
  if (n != 0) std::memcpy(p + 8, data, n);
  put_be32(p + 8 + n, crc32_update(0, p + 4, n + 4));
}

}  // namespace

bool png_stored_supports(const cv::Mat& image) {
  const int t = image.type();
  return t == CV_8UC1 || t == CV_8UC3 || t == CV_16UC1;
}

void encode_png_stored(const cv::Mat& image, std::vector<std::uint8_t>& out,
                       std::vector<std::uint8_t>& scratch) {
  if (image.empty()) throw std::invalid_argument("encode_png_stored: empty image");
  if (!png_stored_supports(image)) {
    throw std::invalid_argument("encode_png_stored: image type " + std::to_string(image.type()) +
                                " is not 8UC1, 8UC3 or 16UC1");
  }
  const std::size_t w = static_cast<std::size_t>(image.cols);
  const std::size_t h = static_cast<std::size_t>(image.rows);
  const int channels = image.channels();
  const bool sixteen = image.depth() == CV_16U;
  const std::size_t row_bytes = w * static_cast<std::size_t>(channels) * (sixteen ? 2 : 1);

  // 1. Scanlines: filter type 0 (None), then the row in PNG's byte order (RGB, big-endian).
  const std::size_t raw_size = h * (row_bytes + 1);
  scratch.resize(raw_size);
  std::uint8_t* r = scratch.data();
  for (std::size_t y = 0; y < h; ++y) {
    *r++ = 0;
    const std::uint8_t* src = image.ptr<std::uint8_t>(static_cast<int>(y));
    if (sixteen) {
      for (std::size_t x = 0; x < w; ++x, src += 2, r += 2) {
        r[0] = src[1];  // cv::Mat holds host (little-endian) order; PNG is big-endian
        r[1] = src[0];
      }
    } else if (channels == 3) {
      for (std::size_t x = 0; x < w; ++x, src += 3, r += 3) {
        r[0] = src[2];
        r[1] = src[1];
        r[2] = src[0];
      }
    } else {
      std::memcpy(r, src, row_bytes);
      r += row_bytes;
    }
  }
  // 2. The file: signature, IHDR, one IDAT holding a zlib stream of stored blocks, IEND.
  constexpr std::size_t kBlock = 65535;  // largest stored block (RFC 1951 3.2.4)
  const std::size_t blocks = raw_size == 0 ? 1 : (raw_size + kBlock - 1) / kBlock;
  const std::size_t zlib_size = 2 + blocks * 5 + raw_size + 4;
  out.clear();
  out.reserve(8 + 25 + 12 + zlib_size + 12);
  static constexpr std::uint8_t kSignature[8] = {0x89, 'P', 'N', 'G', '\r', '\n', 0x1A, '\n'};
  out.insert(out.end(), kSignature, kSignature + 8);

  std::uint8_t ihdr[13];
  put_be32(ihdr, static_cast<std::uint32_t>(w));
  put_be32(ihdr + 4, static_cast<std::uint32_t>(h));
  ihdr[8] = sixteen ? 16 : 8;       // bit depth
  ihdr[9] = channels == 3 ? 2 : 0;  // colour type: truecolour or greyscale
  ihdr[10] = 0;                     // deflate
  ihdr[11] = 0;                     // adaptive filtering (every row uses filter 0)
  ihdr[12] = 0;                     // no interlace
  put_chunk(out, "IHDR", ihdr, sizeof ihdr);

  const std::size_t idat = out.size();
  out.resize(idat + 8 + zlib_size + 4);
  std::uint8_t* p = out.data() + idat;
  put_be32(p, static_cast<std::uint32_t>(zlib_size));
  std::memcpy(p + 4, "IDAT", 4);
  std::uint8_t* z = p + 8;
  *z++ = 0x78;  // CMF: deflate, 32 KiB window
  *z++ = 0x01;  // FLG: fastest, no dictionary; (0x78 * 256 + 0x01) % 31 == 0
  const std::uint8_t* raw = scratch.data();
  std::size_t left = raw_size;
  for (std::size_t b = 0; b < blocks; ++b) {
    const std::size_t n = left < kBlock ? left : kBlock;
    *z++ = b + 1 == blocks ? 1 : 0;  // BFINAL, BTYPE 00 (stored)
    z[0] = static_cast<std::uint8_t>(n);
    z[1] = static_cast<std::uint8_t>(n >> 8);
    z[2] = static_cast<std::uint8_t>(~n);
    z[3] = static_cast<std::uint8_t>(~n >> 8);
    z += 4;
    std::memcpy(z, raw, n);
    z += n;
    raw += n;
    left -= n;
  }
  put_be32(z, adler32_update(1, scratch.data(), raw_size));
  z += 4;
  put_be32(z, crc32_update(0, p + 4, zlib_size + 4));
  put_chunk(out, "IEND", nullptr, 0);
}

}  // namespace trav::io
