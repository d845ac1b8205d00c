// Camera image files (EuRoC/ASL PNGs, ROS CompressedImage payloads) decoded to
// 8-bit grey. 8-bit grey, non-interlaced PNGs, what the simulator, EuRoC and
// most camera drivers write, are decoded here: libdeflate inflates the whole
// image data at once, where libpng streams it row by row through zlib (a third
// of the time, experiments/pipeline_benchmark/README.md).
// Every other PNG (16-bit, colour, palette, interlaced, transparency) and JPEG
// goes to OpenCV; the pixels are the same either way. Nothing else is read.
#pragma once

#include <cstddef>
#include <cstdint>
#include <opencv2/core/mat.hpp>
#include <string>

namespace fmc {

// Decodes `size` bytes of an image file to CV_8UC1 (16-bit images by their
// top byte, or their top 8 of 12 bits when every sample is below 4096: a
// 12-bit sensor's values written unscaled; colour converted to grey). Throws InputError naming
// `origin` and what is wrong (the chunk and byte offset of a corrupt or truncated PNG).
cv::Mat decode_gray_image(const std::uint8_t* data, std::size_t size, const std::string& origin);

// Reads and decodes an image file; throws InputError naming it if it is
// missing, unreadable or undecodable.
cv::Mat read_gray_image(const std::string& file);

}  // namespace fmc
