// libFuzzer target: camera image files (frontends/image_decoder.hpp), our own
// PNG path (chunks, zlib stream, row filters) and OpenCV's for the rest.
#include <cstddef>
#include <cstdint>

#include "core/error.hpp"
#include "frontends/image_decoder.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  try {
    const cv::Mat image = fmc::decode_gray_image(data, size, "fuzz.png");
    if (image.empty() || image.type() != CV_8UC1) __builtin_trap();  // decoded means mono8
  } catch (const fmc::Error&) {
  }
  return 0;
}
