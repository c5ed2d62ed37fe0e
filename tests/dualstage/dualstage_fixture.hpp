// The design every dual-stage test runs on, built once per test binary, and shared checks.
#pragma once

#include <gtest/gtest.h>

#include <functional>
#include <string>

#include "kestrel/dualstage/config.hpp"
#include "kestrel/dualstage/design_procedure.hpp"
#include "kestrel/base/format.hpp"
#include "kestrel/base/invalid_input.hpp"

namespace kestrel::testing {

// The design of docs/dualstage-model.md section 7: the fixed biquad weights of section 4 at
// rho = (8, 22), gamma = 2 gamma_opt (gamma_opt 4.098e-4), 10 kHz.
inline const dualstage::Design& dualstage_design() {
  static const dualstage::Design design = [] {
    dualstage::DesignConfig config = dualstage::default_config(KESTREL_SOURCE_DIR);
    config.weights.source = dualstage::WeightSource::biquad;
    config.weights.auto_rho = false;
    return dualstage::design_dualstage(config).design;
  }();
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
