// The design every dual-stage test runs on, built once per test binary.
#pragma once

#include "kestrel/dualstage/design.hpp"
#include "kestrel/dualstage/reference_design.hpp"

namespace kestrel::testing {

inline const dualstage::Design& dualstage_design() {
  static const dualstage::Design design = dualstage::reference_design();
  return design;
}

}  // namespace kestrel::testing
