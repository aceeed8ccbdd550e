// continuation.json as `continue --resume DIR` reads it
// (studies/continue_path.hpp: stored_arguments). Input: the file. Either it is
// refused with a one-line InputError, or the arguments read round-trip: stored
// again (arguments_json) and read back, they are the same.
#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <string>

#include "fuzz_support.hpp"
#include "studies/continue_path.hpp"

using namespace statlin;

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::filesystem::path dir = fuzz::scratch_dir() / "path";
  std::filesystem::create_directories(dir);
  const std::string file = (dir / "continuation.json").string();
  {
    std::ofstream out(file, std::ios::binary | std::ios::trunc);
    out.write(reinterpret_cast<const char*>(data), static_cast<std::streamsize>(size));
  }
  fuzz::expect_read_or_refusal([&] {
    const ContinuePathOptions read = stored_arguments(dir.string(), {});
    const nlohmann::json stored = arguments_json(read);
    {
      std::ofstream out(file, std::ios::binary | std::ios::trunc);
      out << nlohmann::json{{"arguments", stored}, {"status", "running"}}.dump(1);
    }
    ContinuePathOptions again;
    try {
      again = stored_arguments(dir.string(), {});
    } catch (const InputError& e) {
      fuzz::finding(std::string("stored arguments do not read back: ") + e.what());
    }
    fuzz::require(arguments_json(again) == stored, "continuation.json round trip: other values");
  });
  return 0;
}
