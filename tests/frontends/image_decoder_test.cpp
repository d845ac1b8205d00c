#include "frontends/image_decoder.hpp"

#include <gtest/gtest.h>
#include <zlib.h>

#include <filesystem>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <random>
#include <vector>

#include "core/error.hpp"
#include "tests/support/error_message.hpp"
#include "tests/support/hex.hpp"

namespace fmc {
namespace {

using Bytes = std::vector<std::uint8_t>;

void put_u32(Bytes& out, std::uint32_t v) {
  for (int shift = 24; shift >= 0; shift -= 8) out.push_back(static_cast<std::uint8_t>(v >> shift));
}

void put_chunk(Bytes& out, const char* type, const Bytes& body) {
  put_u32(out, static_cast<std::uint32_t>(body.size()));
  Bytes typed(type, type + 4);
  typed.insert(typed.end(), body.begin(), body.end());
  out.insert(out.end(), typed.begin(), typed.end());
  put_u32(out, static_cast<std::uint32_t>(crc32(0, typed.data(), static_cast<uInt>(typed.size()))));
}

std::uint8_t paeth(int a, int b, int c) {
  const int p = a + b - c, pa = std::abs(p - a), pb = std::abs(p - b), pc = std::abs(p - c);
  return static_cast<std::uint8_t>(pa <= pb && pa <= pc ? a : (pb <= pc ? b : c));
}

// An 8-bit grey PNG whose row y is filtered with filter_of(y) (the encoder
// of ISO/IEC 15948 Sec. 9, written from the specification), its zlib stream
// split over IDAT chunks of `idat_size` bytes; extra chunks go before IDAT.
Bytes encode_gray8_png(const cv::Mat& image, int (*filter_of)(int), std::size_t idat_size,
                       const std::vector<std::pair<const char*, Bytes>>& extra = {}) {
  Bytes filtered;
  for (int y = 0; y < image.rows; ++y) {
    const int filter = filter_of(y);
    filtered.push_back(static_cast<std::uint8_t>(filter));
    const std::uint8_t* row = image.ptr<std::uint8_t>(y);
    for (int x = 0; x < image.cols; ++x) {
      const int a = x > 0 ? row[x - 1] : 0, b = y > 0 ? image.at<std::uint8_t>(y - 1, x) : 0;
      const int c = x > 0 && y > 0 ? image.at<std::uint8_t>(y - 1, x - 1) : 0;
      const int predicted[] = {0, a, b, (a + b) / 2, paeth(a, b, c)};
      filtered.push_back(static_cast<std::uint8_t>(row[x] - predicted[filter]));
    }
  }
  uLongf packed_size = compressBound(static_cast<uLong>(filtered.size()));
  Bytes packed(packed_size);
  EXPECT_EQ(compress2(packed.data(), &packed_size, filtered.data(),
                      static_cast<uLong>(filtered.size()), 6),
            Z_OK);
  packed.resize(packed_size);
  Bytes png = {0x89, 'P', 'N', 'G', '\r', '\n', 0x1a, '\n'};
  Bytes header;
  put_u32(header, static_cast<std::uint32_t>(image.cols));
  put_u32(header, static_cast<std::uint32_t>(image.rows));
  header.insert(header.end(), {8, 0, 0, 0, 0});
  put_chunk(png, "IHDR", header);
  for (const auto& [type, body] : extra) put_chunk(png, type, body);
  for (std::size_t at = 0; at < packed.size(); at += idat_size)
    put_chunk(png, "IDAT",
              Bytes(packed.begin() + static_cast<long>(at),
                    packed.begin() + static_cast<long>(std::min(packed.size(), at + idat_size))));
  put_chunk(png, "IEND", {});
  return png;
}

cv::Mat noisy_gradient(int rows, int cols, unsigned seed) {
  std::mt19937 random(seed);
  std::uniform_int_distribution<int> noise(-20, 20);
  cv::Mat image(rows, cols, CV_8UC1);
  for (int y = 0; y < rows; ++y)
    for (int x = 0; x < cols; ++x)
      image.at<std::uint8_t>(y, x) = cv::saturate_cast<std::uint8_t>(x + 2 * y + noise(random));
  return image;
}

cv::Mat reference(const Bytes& bytes, int flags = cv::IMREAD_GRAYSCALE) {
  return cv::imdecode(
      cv::Mat(1, static_cast<int>(bytes.size()), CV_8UC1, const_cast<std::uint8_t*>(bytes.data())),
      flags);
}

bool identical(const cv::Mat& a, const cv::Mat& b) {
  return a.size() == b.size() && a.type() == b.type() && cv::countNonZero(a != b) == 0;
}

// Every row filter, alone and mixed, and IDAT split in many chunks or one:
// the pixels are libpng's (through OpenCV) to the bit.
TEST(ImageDecoder, Gray8PngGivesLibpngsPixelsForEveryFilter) {
  const cv::Mat image = noisy_gradient(37, 53, 1);
  int (*const filters[])(int) = {[](int) { return 0; }, [](int) { return 1; },
                                 [](int) { return 2; }, [](int) { return 3; },
                                 [](int) { return 4; }, [](int y) { return y % 5; }};
  for (int f = 0; f < 6; ++f)
    for (const std::size_t idat_size : {std::size_t{17}, std::size_t{1} << 20}) {
      const Bytes png = encode_gray8_png(image, filters[f], idat_size);
      const cv::Mat decoded = decode_gray_image(png.data(), png.size(), "mem.png");
      EXPECT_TRUE(identical(decoded, image)) << "filter set " << f << ", IDAT " << idat_size;
      EXPECT_TRUE(identical(decoded, reference(png))) << "filter set " << f;
    }
  // What OpenCV itself writes (the simulator's frames), at two levels.
  for (const int level : {1, 9}) {
    std::vector<std::uint8_t> png;
    ASSERT_TRUE(cv::imencode(".png", image, png, {cv::IMWRITE_PNG_COMPRESSION, level}));
    EXPECT_TRUE(identical(decode_gray_image(png.data(), png.size(), "cv.png"), image));
  }
}

// Formats this reader leaves to OpenCV decode as OpenCV does: 16-bit, colour,
// JPEG, and a grey PNG with a transparent value.
TEST(ImageDecoder, OtherFormatsDecodeAsOpenCvDoes) {
  const cv::Mat gray = noisy_gradient(24, 32, 2);
  cv::Mat wide, colour;
  gray.convertTo(wide, CV_16UC1, 200.0);
  cv::merge(std::vector<cv::Mat>{gray, 255 - gray, gray / 2}, colour);
  for (const auto& [extension, image] : std::vector<std::pair<std::string, cv::Mat>>{
           {".png", wide}, {".png", colour}, {".jpg", gray}, {".jpg", colour}}) {
    std::vector<std::uint8_t> bytes;
    ASSERT_TRUE(cv::imencode(extension, image, bytes));
    EXPECT_TRUE(
        identical(decode_gray_image(bytes.data(), bytes.size(), "x" + extension), reference(bytes)))
        << extension << " of type " << image.type();
  }
  const Bytes transparent =
      encode_gray8_png(gray, [](int) { return 1; }, 1 << 20, {{"tRNS", {0, 7}}});
  EXPECT_TRUE(identical(decode_gray_image(transparent.data(), transparent.size(), "t.png"),
                        reference(transparent)));
}

// A 12-bit sensor's samples in a 16-bit PNG: scaled to the 16-bit range (the
// PNG convention) the top byte is the image; unscaled (every sample below
// 4096, as many drivers write them) its top 8 of 12 bits are, where the top
// byte would be 0-15 and the tags and corners lost.
TEST(ImageDecoder, TwelveBitSamplesInSixteenBitPngsKeepTheirRange) {
  const cv::Mat gray = noisy_gradient(24, 32, 5);
  cv::Mat unscaled, scaled;
  gray.convertTo(unscaled, CV_16UC1, 16.0, 7.0);  // 12 bits: 7..4087
  gray.convertTo(scaled, CV_16UC1, 256.0, 100.0);
  for (const auto& [name, image] :
       std::vector<std::pair<std::string, cv::Mat>>{{"unscaled", unscaled}, {"scaled", scaled}}) {
    std::vector<std::uint8_t> bytes;
    ASSERT_TRUE(cv::imencode(".png", image, bytes));
    const cv::Mat decoded = decode_gray_image(bytes.data(), bytes.size(), name + ".png");
    ASSERT_EQ(decoded.type(), CV_8UC1) << name;
    EXPECT_TRUE(identical(decoded, gray)) << name;
  }
}

// A cut or damaged file is an InputError naming it and what is wrong, at
// every length, never a crash or a silently partial image.
TEST(ImageDecoder, TruncatedOrCorruptPngNamesFileAndPlace) {
  const Bytes png = encode_gray8_png(
      noisy_gradient(20, 30, 3), [](int y) { return y % 5; }, 64);
  for (std::size_t cut = 1; cut < png.size(); ++cut) {
    const std::string message =
        test::error_of([&] { decode_gray_image(png.data(), cut, "cut.png"); });
    EXPECT_EQ(message.rfind("cut.png: ", 0), 0u) << "cut at " << cut << ": " << message;
  }
  // Signature 8 bytes, IHDR 25, then IDAT chunks of 76: the second at byte 109.
  ASSERT_GT(png.size(), 109u + 76u + 12u);
  EXPECT_EQ(test::error_of([&] { decode_gray_image(png.data(), 131, "cut.png"); }),
            "cut.png: truncated PNG (chunk IDAT at byte 109 needs 64 bytes, 10 are left)");
  Bytes flipped = png;
  flipped[120] ^= 0x10;  // inside the second IDAT chunk's data
  EXPECT_EQ(test::error_of([&] { decode_gray_image(flipped.data(), flipped.size(), "bad.png"); }),
            "bad.png: corrupt PNG (CRC mismatch in chunk IDAT at byte 109)");
  // A valid file whose row 2 has the undefined filter type 5.
  const Bytes bad_filter = encode_gray8_png(
      noisy_gradient(4, 5, 4), [](int) { return 0; }, 1 << 20);
  std::vector<std::uint8_t> rows(4 * 6, 1);
  for (int y = 0; y < 4; ++y) rows[static_cast<std::size_t>(y) * 6] = y == 2 ? 5 : 0;
  uLongf size = compressBound(static_cast<uLong>(rows.size()));
  Bytes packed(size);
  ASSERT_EQ(compress2(packed.data(), &size, rows.data(), static_cast<uLong>(rows.size()), 6), Z_OK);
  packed.resize(size);
  Bytes crafted(bad_filter.begin(), bad_filter.begin() + 33);  // signature and IHDR
  put_chunk(crafted, "IDAT", packed);
  put_chunk(crafted, "IEND", {});
  EXPECT_EQ(test::error_of([&] { decode_gray_image(crafted.data(), crafted.size(), "f.png"); }),
            "f.png: corrupt PNG (row 2 has filter type 5, expected 0-4)");
  EXPECT_EQ(test::error_of([&] { decode_gray_image(png.data(), 0, "empty.png"); }),
            "empty.png: empty image file");
  // A header asking for 65536 x 65536 pixels from a few bytes is refused
  // before anything is allocated; a flat image (deflate's best case) is not.
  Bytes huge(crafted.begin(), crafted.begin() + 8);
  Bytes header;
  put_u32(header, 65536);
  put_u32(header, 65536);
  header.insert(header.end(), {8, 0, 0, 0, 0});
  put_chunk(huge, "IHDR", header);
  put_chunk(huge, "IDAT", packed);
  put_chunk(huge, "IEND", {});
  EXPECT_EQ(test::error_of([&] { decode_gray_image(huge.data(), huge.size(), "h.png"); }),
            "h.png: corrupt PNG (" + std::to_string(packed.size()) +
                " bytes of image data cannot hold 65536x65536 pixels)");
  const cv::Mat flat(1000, 1000, CV_8UC1, cv::Scalar(7));
  const Bytes flat_png = encode_gray8_png(
      flat, [](int) { return 0; }, 1 << 20);
  EXPECT_TRUE(identical(decode_gray_image(flat_png.data(), flat_png.size(), "f.png"), flat));
  EXPECT_EQ(test::error_of([] { read_gray_image("/nonexistent/x.png"); }),
            "/nonexistent/x.png: missing or unreadable image");
}

// Real camera files: EuRoC's own PNGs give OpenCV's pixels.
// Found by tests/fuzz/fuzz_image: a JPEG header of 50372 x 50372 pixels made
// OpenCV throw cv::Exception through the decoder; it is an InputError.
TEST(ImageDecoder, AJpegOpenCvRefusesIsAnInputError) {
  const std::string hex =
      "ffd8ffe100000001ffdb004300303030c4c4c4c4c4c4c4c4c4c4c4c4c4c4c4c4c4c4c4ffffffffff"
      "ff26b4c4c4c4c4c5c4c4c4c4c4c4c4c4c4c4c4c4c4c4c4c43030303030fc11131415151518ffdb00"
      "430103040405043a0509050509140d0b261414141414141414141414141414143a2f2f1414141414"
      "1414141428145414101414141414141414141414141414141414ffc0001108c4c4c4c40300110001"
      "1101021101ff010000e1d81af1ffda000c03000001110211003f00";
  const Bytes jpeg = test::bytes_from_hex(hex);
  const std::string message =
      test::error_of([&] { decode_gray_image(jpeg.data(), jpeg.size(), "huge.jpg"); });
  EXPECT_EQ(message.rfind("huge.jpg: undecodable image (", 0), 0u) << message;
  EXPECT_EQ(message.find('\n'), std::string::npos) << message;
}

// Found by tests/fuzz/fuzz_image: bytes that are no PNG or JPEG but carry
// DICOM's "DICM" at byte 128 went through imdecode to GDCM, whose assert
// aborted the process; only PNG and JPEG reach OpenCV now.
TEST(ImageDecoder, OnlyPngAndJpegReachOpenCv) {
  const std::string hex =
      "89504e470d0a1a0d0a1affd8ff01ffdb004300030202fdfdfdf7f3f5f3ed0b0a0b0ba5a5a5a5a5a5"
      "a5a5a5a5a5a5a5a5a5a5a5a5a5a5a5a5a50d0e12100d0e110e101113141515150c0f171816141812"
      "141d14ffdb094301035ef1ffda000a0000630c0c0300402a17e154c5420b10060001110211ffffa5"
      "ffffff8000f13f414449434d0232";
  const Bytes dicom = test::bytes_from_hex(hex);
  EXPECT_EQ(test::error_of([&] { decode_gray_image(dicom.data(), dicom.size(), "x.dcm"); }),
            "x.dcm: not a PNG or JPEG image");
  std::vector<std::uint8_t> bmp;
  ASSERT_TRUE(cv::imencode(".bmp", noisy_gradient(8, 8, 1), bmp));
  EXPECT_EQ(test::error_of([&] { decode_gray_image(bmp.data(), bmp.size(), "x.bmp"); }),
            "x.bmp: not a PNG or JPEG image");
}

TEST(ImageDecoder, RealEurocFramesGiveOpenCvsPixels) {
  const std::string dir =
      std::string(FMC_SHARED_DIR) + "/data/real/euroc_v101_micro/mav0/cam0/data";
  if (!std::filesystem::is_directory(dir))
    GTEST_SKIP() << "real EuRoC folder absent (" << dir << ")";
  int checked = 0;
  for (const auto& entry : std::filesystem::directory_iterator(dir)) {
    if (entry.path().extension() != ".png" || checked >= 10) continue;
    const std::string file = entry.path().string();
    EXPECT_TRUE(identical(read_gray_image(file), cv::imread(file, cv::IMREAD_GRAYSCALE))) << file;
    ++checked;
  }
  EXPECT_EQ(checked, 10);
}

}  // namespace
}  // namespace fmc
