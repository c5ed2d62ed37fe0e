// The design every dual-stage test runs on, built once per test binary, and shared checks.
#pragma once

#include <gtest/gtest.h>

#include <functional>
#include <string>

#include "kestrel/dualstage/design.hpp"
#include "kestrel/dualstage/reference_design.hpp"
#include "kestrel/solvers/common.hpp"

namespace kestrel::testing {

inline const dualstage::Design& dualstage_design() {
  static const dualstage::Design design = dualstage::reference_design();
  return design;
}

// The call throws InvalidInput whose message contains fragment.
inline void expect_invalid(const std::function<void()>& call, const std::string& fragment) {
  try {
    call();
    ADD_FAILURE() << "expected InvalidInput containing '" << fragment << "'";
  } catch (const InvalidInput& error) {
    EXPECT_NE(std::string(error.what()).find(fragment), std::string::npos) << error.what();
  }
}

}  // namespace kestrel::testing
