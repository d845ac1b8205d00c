// libFuzzer target: MCAP files (frontends/mcap.hpp): every record in file
// order, the summary, then every message through the chunk index.
#include <cstddef>
#include <cstdint>

#include "core/error.hpp"
#include "frontends/mcap.hpp"
#include "tests/fuzz/fuzz_input.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string path = fmc::fuzz::as_file(data, size, ".mcap");
  try {
    fmc::mcap::McapReader records(path);
    while (records.next()) {
    }
  } catch (const fmc::Error&) {
  }
  try {
    fmc::mcap::McapReader reader(path);
    (void)reader.summary();
    reader.messages([](const fmc::mcap::ChannelMessage&) {});
  } catch (const fmc::Error&) {
  }
  return 0;
}
