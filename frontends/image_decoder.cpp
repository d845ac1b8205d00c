// PNG (ISO/IEC 15948): signature, then chunks of [length, type, data, CRC-32
// of type and data]; IHDR first, the zlib stream split over IDAT chunks, IEND
// last. Each row of the inflated data is a filter byte and the filtered bytes
// (Sec. 9 of the specification: None, Sub, Up, Average, Paeth).
#include "frontends/image_decoder.hpp"

#include <libdeflate.h>

#include <cstdlib>
#include <cstring>
#include <fstream>
#include <memory>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <optional>
#include <vector>

#include "core/error.hpp"

namespace fmc {
namespace {

constexpr std::uint8_t kPngSignature[8] = {0x89, 'P', 'N', 'G', '\r', '\n', 0x1a, '\n'};

std::uint32_t big_endian_u32(const std::uint8_t* p) {
  return (std::uint32_t{p[0]} << 24) | (std::uint32_t{p[1]} << 16) | (std::uint32_t{p[2]} << 8) |
         std::uint32_t{p[3]};
}

struct DecompressorDeleter {
  void operator()(libdeflate_decompressor* d) const { libdeflate_free_decompressor(d); }
};

libdeflate_decompressor& thread_decompressor() {
  thread_local const std::unique_ptr<libdeflate_decompressor, DecompressorDeleter> decompressor(
      libdeflate_alloc_decompressor());
  if (!decompressor) throw std::bad_alloc();
  return *decompressor;
}

std::uint8_t paeth(int a, int b, int c) {  // left, up, up-left (Sec. 9.4)
  const int pa = std::abs(b - c), pb = std::abs(a - c), pc = std::abs(a + b - 2 * c);
  return static_cast<std::uint8_t>(pa <= pb && pa <= pc ? a : (pb <= pc ? b : c));
}

// Reverses the row filters of 8-bit grey (one byte per pixel) into `image`.
// The pixel to the left is carried in a register: read back from `out`, every
// byte would wait for the store before it.
void unfilter(const std::uint8_t* filtered, cv::Mat& image, const std::string& origin) {
  const int width = image.cols;
  const std::vector<std::uint8_t> zeros(static_cast<std::size_t>(width), 0);
  const std::uint8_t* up = zeros.data();
  for (int y = 0; y < image.rows; ++y) {
    const std::uint8_t filter = filtered[0];
    const std::uint8_t* in = filtered + 1;
    std::uint8_t* out = image.ptr<std::uint8_t>(y);
    std::uint8_t left = 0, up_left = 0;
    switch (filter) {
      case 0:
        std::memcpy(out, in, static_cast<std::size_t>(width));
        break;
      case 1:
        for (int x = 0; x < width; ++x) out[x] = left = static_cast<std::uint8_t>(in[x] + left);
        break;
      case 2:
        for (int x = 0; x < width; ++x) out[x] = static_cast<std::uint8_t>(in[x] + up[x]);
        break;
      case 3:
        for (int x = 0; x < width; ++x)
          out[x] = left = static_cast<std::uint8_t>(in[x] + ((left + up[x]) >> 1));
        break;
      case 4:
        for (int x = 0; x < width; ++x) {
          const std::uint8_t above = up[x];
          out[x] = left = static_cast<std::uint8_t>(in[x] + paeth(left, above, up_left));
          up_left = above;
        }
        break;
      default:
        throw InputError(origin + ": corrupt PNG (row " + std::to_string(y) + " has filter type " +
                         std::to_string(filter) + ", expected 0-4)");
    }
    up = out;
    filtered += width + 1;
  }
}

// The image if `data` is an 8-bit grey, non-interlaced PNG without
// transparency; nothing if it is another image (OpenCV's to decode).
std::optional<cv::Mat> decode_gray8_png(const std::uint8_t* data, std::size_t size,
                                        const std::string& origin) {
  if (size < 8 || std::memcmp(data, kPngSignature, 8) != 0) return std::nullopt;
  // Per-thread scratch, reused frame after frame (no allocation per image).
  thread_local std::vector<std::uint8_t> zlib_stream, filtered;
  zlib_stream.clear();
  std::uint32_t width = 0, height = 0;
  bool ended = false;
  std::size_t offset = 8;
  while (!ended) {
    if (size - offset < 12)
      throw InputError(origin + ": truncated PNG (" + std::to_string(size) +
                       " bytes, no IEND chunk)");
    const std::uint32_t length = big_endian_u32(data + offset);
    const std::uint8_t* type = data + offset + 4;
    const std::string name(reinterpret_cast<const char*>(type), 4);
    const std::string where = "chunk " + name + " at byte " + std::to_string(offset);
    if (length > 0x7fffffffu || length > size - offset - 12)
      throw InputError(origin + ": truncated PNG (" + where + " needs " + std::to_string(length) +
                       " bytes, " + std::to_string(size - offset - 12) + " are left)");
    const std::uint8_t* body = type + 4;
    if (libdeflate_crc32(0, type, length + 4) != big_endian_u32(body + length))
      throw InputError(origin + ": corrupt PNG (CRC mismatch in " + where + ")");
    if (offset == 8) {
      if (name != "IHDR" || length != 13)
        throw InputError(origin + ": corrupt PNG (first chunk is " + name + ", expected IHDR)");
      width = big_endian_u32(body);
      height = big_endian_u32(body + 4);
      const bool gray8 = body[8] == 8 && body[9] == 0 && body[10] == 0 && body[11] == 0;
      if (!gray8 || body[12] != 0) return std::nullopt;  // other layouts, or interlaced
      if (width == 0 || height == 0 || width > 1u << 16 || height > 1u << 16)
        throw InputError(origin + ": PNG of " + std::to_string(width) + "x" +
                         std::to_string(height) + " pixels (expected 1 to 65536 each way)");
    } else if (name == "IDAT") {
      zlib_stream.insert(zlib_stream.end(), body, body + length);
    } else if (name == "IEND") {
      ended = true;
    } else if (name == "tRNS" || (type[0] & 0x20) == 0) {
      return std::nullopt;  // transparency, or a critical chunk this reader does not know
    }
    offset += 12 + length;
  }
  const std::size_t row_bytes = std::size_t{width} + 1;
  // Deflate expands at most 1032-fold (a 258-byte match in two 1-bit codes):
  // a header asking for more than that of the data is corrupt, and is not
  // allocated.
  if (row_bytes * height > 1032 * (zlib_stream.size() + 1))
    throw InputError(origin + ": corrupt PNG (" + std::to_string(zlib_stream.size()) +
                     " bytes of image data cannot hold " + std::to_string(width) + "x" +
                     std::to_string(height) + " pixels)");
  filtered.resize(row_bytes * height);
  std::size_t inflated = 0;
  const libdeflate_result result =
      libdeflate_zlib_decompress(&thread_decompressor(), zlib_stream.data(), zlib_stream.size(),
                                 filtered.data(), filtered.size(), &inflated);
  if (result == LIBDEFLATE_INSUFFICIENT_SPACE)
    throw InputError(origin + ": corrupt PNG (image data longer than " + std::to_string(height) +
                     " rows of " + std::to_string(width) + " pixels)");
  if (result != LIBDEFLATE_SUCCESS)
    throw InputError(origin + ": corrupt PNG (image data is no valid zlib stream, " +
                     std::to_string(zlib_stream.size()) + " bytes in IDAT)");
  if (inflated != filtered.size())
    throw InputError(origin + ": truncated PNG (image data ends after " +
                     std::to_string(inflated / row_bytes) + " of " + std::to_string(height) +
                     " rows)");
  cv::Mat image(static_cast<int>(height), static_cast<int>(width), CV_8UC1);
  unfilter(filtered.data(), image, origin);
  return image;
}

}  // namespace

cv::Mat decode_gray_image(const std::uint8_t* data, std::size_t size, const std::string& origin) {
  if (std::optional<cv::Mat> png = decode_gray8_png(data, size, origin)) return std::move(*png);
  if (size == 0) throw InputError(origin + ": empty image file");
  // Only PNG and JPEG go on to OpenCV: imdecode would try every codec it
  // has (DICOM, JPEG 2000, TIFF, ...), and one of them aborts on a
  // malformed header (GDCM's assert, found by tests/fuzz/fuzz_image).
  static constexpr std::uint8_t kPng[] = {0x89, 'P', 'N', 'G', 0x0d, 0x0a, 0x1a, 0x0a};
  static constexpr std::uint8_t kJpeg[] = {0xff, 0xd8, 0xff};
  const bool png = size >= sizeof kPng && std::memcmp(data, kPng, sizeof kPng) == 0;
  const bool jpeg = size >= sizeof kJpeg && std::memcmp(data, kJpeg, sizeof kJpeg) == 0;
  if (!png && !jpeg) throw InputError(origin + ": not a PNG or JPEG image");
  const cv::Mat bytes(1, static_cast<int>(size), CV_8UC1, const_cast<std::uint8_t*>(data));
  const auto imdecode = [&](int flags) {
    try {
      return cv::imdecode(bytes, flags);
    } catch (const cv::Exception& e) {
      // OpenCV refuses some headers by throwing (a JPEG of 50000 x 50000
      // pixels: tests/fuzz/fuzz_image).
      throw InputError(origin + ": undecodable image (" + e.err + ")");
    }
  };
  const cv::Mat gray = imdecode(cv::IMREAD_GRAYSCALE | cv::IMREAD_ANYDEPTH);
  if (gray.empty())
    throw InputError(origin + ": undecodable image (not a PNG or JPEG OpenCV reads)");
  if (gray.depth() == CV_16U) {
    // The PNG convention scales a 12-bit sensor's samples to the 16-bit
    // range (the top byte is then the 8-bit image), but many camera drivers
    // write them unscaled: every sample below 4096. Such an image is taken
    // as 12-bit (its top 8 of 12 bits), where the top byte would leave 0-15.
    double max = 0.0;
    cv::minMaxLoc(gray, nullptr, &max);
    const int shift = max < 4096.0 ? 4 : 8;
    cv::Mat eight(gray.size(), CV_8UC1);
    for (int r = 0; r < gray.rows; ++r) {
      const std::uint16_t* in = gray.ptr<std::uint16_t>(r);
      std::uint8_t* out = eight.ptr<std::uint8_t>(r);
      for (int c = 0; c < gray.cols; ++c) out[c] = static_cast<std::uint8_t>(in[c] >> shift);
    }
    return eight;
  }
  if (gray.depth() != CV_8U) return imdecode(cv::IMREAD_GRAYSCALE);
  return gray;
}

cv::Mat read_gray_image(const std::string& file) {
  std::ifstream in(file, std::ios::binary | std::ios::ate);
  if (!in) throw InputError(file + ": missing or unreadable image");
  const std::streamsize size = in.tellg();
  if (size < 0) throw InputError(file + ": unreadable image");
  thread_local std::vector<std::uint8_t> bytes;
  bytes.resize(static_cast<std::size_t>(size));
  in.seekg(0);
  if (size > 0 && !in.read(reinterpret_cast<char*>(bytes.data()), size))
    throw InputError(file + ": read error after " + std::to_string(in.gcount()) + " of " +
                     std::to_string(size) + " bytes");
  return decode_gray_image(bytes.data(), bytes.size(), file);
}

}  // namespace fmc
