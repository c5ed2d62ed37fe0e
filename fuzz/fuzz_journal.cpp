// Any byte string saved as a Monte-Carlo journal must either give rows that each read as the
// draw of their run, or raise InvalidInput (what `dualstage montecarlo --resume` relies on).
#include "fuzz_support.hpp"
#include "kestrel/campaign/campaign.hpp"
#include "kestrel/dualstage/simulation_io.hpp"
#include "kestrel/io/model_json.hpp"
#include "kestrel/base/format.hpp"
#include "kestrel/base/invalid_input.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const auto path = kestrel::fuzz::scratch_file(data, size, ".journal");
  const kestrel::dualstage::TruthPlantSettings truth;
  kestrel::campaign::Task task;
  task.runs = 8;
  task.header = "fuzz";
  task.check_row = [&](std::int64_t i, const std::string& row) {
    if (kestrel::dualstage::draw_from_json(kestrel::io::parse_json(row), truth).index != i)
      throw kestrel::InvalidInput("its index differs from the run's");
  };
  try {
    const auto rows = kestrel::campaign::read_journal(path, task);
    if (rows.size() != 8) __builtin_trap();
    for (std::size_t i = 0; i < rows.size(); ++i)
      if (!rows[i].empty() &&
          kestrel::dualstage::draw_from_json(kestrel::io::parse_json(rows[i]), truth).index !=
              static_cast<int>(i))
        __builtin_trap();
  } catch (const kestrel::InvalidInput&) {
  }
  return 0;
}
