// Any byte string must either read as a care/dare problem (square A, Q matching it) or raise
// InvalidInput.
#include <string_view>

#include "kestrel/io/model_json.hpp"
#include "kestrel/io/riccati_problem.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string_view text(reinterpret_cast<const char*>(data), size);
  try {
    const auto problem =
        kestrel::io::riccati_problem_from_json(kestrel::io::parse_json(text), "fuzz");
    if (problem.A.rows() != problem.A.cols() || problem.Q.rows() != problem.A.rows())
      __builtin_trap();
  } catch (const kestrel::InvalidInput&) {
  }
  return 0;
}
