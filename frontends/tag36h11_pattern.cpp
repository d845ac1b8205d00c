#include "frontends/tag36h11_pattern.hpp"

#include <apriltag/apriltag.h>
#include <apriltag/common/image_u8.h>
#include <apriltag/tag36h11.h>

#include <cstdlib>
#include <memory>
#include <string>

#include "core/error.hpp"

namespace fmc {

TagPattern tag36h11_pattern(int id) {
  const std::unique_ptr<apriltag_family_t, void (*)(apriltag_family_t*)> family(tag36h11_create(),
                                                                                tag36h11_destroy);
  if (id < 0 || id >= static_cast<int>(family->ncodes))
    throw Error("tag id " + std::to_string(id) + " is beyond the tag36h11 family (0-" +
                std::to_string(family->ncodes - 1) + ")");
  image_u8_t* image = apriltag_to_image(family.get(), static_cast<uint32_t>(id));
  TagPattern pattern;
  pattern.cells = image->width;
  pattern.white.resize(static_cast<std::size_t>(image->width * image->height));
  for (int r = 0; r < image->height; ++r) {
    for (int c = 0; c < image->width; ++c)
      pattern.white[static_cast<std::size_t>(r * image->width + c)] =
          image->buf[r * image->stride + c] > 127 ? 1 : 0;
  }
  // Debian's libapriltag 3.3 does not export image_u8_destroy; it is these two frees.
  std::free(image->buf);
  std::free(image);
  return pattern;
}

}  // namespace fmc
