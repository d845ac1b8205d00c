#include "core/crc32.hpp"

#include <zlib.h>

#include <algorithm>
#include <limits>

namespace fmc {

// zlib's crc32 is the same CRC, word at a time (a byte-wise table was slow
// enough to dominate an MCAP read: experiments/bag_read_benchmark/README.md).
std::uint32_t crc32(const void* data, const std::size_t size, const std::uint32_t crc) {
  const auto* bytes = static_cast<const Bytef*>(data);
  uLong c = crc;
  std::size_t done = 0;
  while (done < size) {
    const auto n =
        static_cast<uInt>(std::min<std::size_t>(size - done, std::numeric_limits<uInt>::max()));
    c = ::crc32(c, bytes + done, n);
    done += n;
  }
  return static_cast<std::uint32_t>(c);
}

}  // namespace fmc
