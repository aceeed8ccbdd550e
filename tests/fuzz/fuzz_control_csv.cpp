// The CSV readers: simulate's control file (io/control_file.hpp) and a
// continuation's path.csv as --resume reads it (io/csv.hpp, PathRow::parse).
// Input: one byte choosing the problem (of the registry, by index), one byte
// choosing the reader (even: control file, odd: path.csv), then the file.
// A control file read gives a valid law (strictly increasing knots from 0 to
// 1, finite values) and a positive finite tf; a path.csv read writes back
// (format_csv) to a file that reads to the same numbers.
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstring>
#include <string>
#include <vector>

#include "fuzz_support.hpp"
#include "io/control_file.hpp"
#include "io/csv.hpp"
#include "problems/registry.hpp"
#include "studies/continue_path.hpp"

using namespace statlin;

namespace {

struct Problems {
  std::vector<ProblemInstance> solver_form, exported;
};

// Built once: a config is not what this harness reads.
const Problems& problems() {
  static const Problems p = [] {
    Problems all;
    for (const auto& e : problem_registry()) {
      all.solver_form.push_back(load_problem(e.name, {}));
      all.exported.push_back(in_exported_form(all.solver_form.back()));
    }
    return all;
  }();
  return p;
}

bool same_bits(double a, double b) {
  return std::memcmp(&a, &b, sizeof a) == 0;
}

void read_control(const std::string& path, const Ocp& ocp) {
  const ControlFile c = read_control_file(path, ocp);
  fuzz::require(std::isfinite(c.tf) && c.tf > 0, "control file: tf not positive and finite");
  try {
    c.law.validate();
  } catch (const InputError& e) {
    fuzz::finding(std::string("control file read into an invalid law: ") + e.what());
  }
  fuzz::require(c.law.values.allFinite(), "control file: a value not finite");
  fuzz::require(c.law.nu() == ocp.nu(), "control file: not nu controls");
}

void read_path(const std::string& path, const Ocp& ocp) {
  const CsvTable t = read_csv(path, /*allow_nan=*/true);
  for (std::size_t r = 0; r < t.rows.size(); ++r) (void)PathRow::parse(t, r, ocp, path);
  // Written as the continuation writes it, read again: the same numbers.
  const std::string text = format_csv(t.header, t.rows);
  const std::string again_path = fuzz::write_scratch(
      "path-again.csv", reinterpret_cast<const std::uint8_t*>(text.data()), text.size());
  CsvTable again;
  try {
    again = read_csv(again_path, true);
  } catch (const InputError& e) {
    fuzz::finding(std::string("a written path.csv does not read back: ") + e.what());
  }
  fuzz::require(again.header == t.header && again.rows.size() == t.rows.size(),
                "path.csv round trip: other header or row count");
  for (std::size_t r = 0; r < t.rows.size(); ++r)
    for (std::size_t i = 0; i < t.rows[r].size(); ++i)
      fuzz::require(same_bits(t.rows[r][i], again.rows[r][i]) ||
                        (std::isnan(t.rows[r][i]) && std::isnan(again.rows[r][i])),
                    "path.csv round trip: another number");
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  if (size < 2) return 0;
  const Problems& p = problems();
  const std::size_t which = data[0] % p.exported.size();
  const bool path_csv = (data[1] & 1) != 0;
  const std::string file =
      fuzz::write_scratch(path_csv ? "path.csv" : "control.csv", data + 2, size - 2);
  fuzz::expect_read_or_refusal([&] {
    if (path_csv)
      read_path(file, *p.solver_form[which].ocp);
    else
      read_control(file, *p.exported[which].ocp);
  });
  return 0;
}
