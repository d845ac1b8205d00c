// CRC-32 (IEEE 802.3, reflected polynomial 0xEDB88320, as zlib's crc32 and
// the MCAP format use it), incrementally: crc32(b, crc32(a)) == crc32(a + b).
#pragma once

#include <cstddef>
#include <cstdint>

namespace fmc {

std::uint32_t crc32(const void* data, std::size_t size, std::uint32_t crc = 0);

}  // namespace fmc
