// The runtime dual-stage controller (controller_step) as a self-contained C++ module: the
// discrete H-inf law with the W1/W2 states, the model compensation of the model's Compensation,
// the adaptation with projection, the amplifier clip, and a NaN/Inf guard. Same rules as the
// state-space module (kestrel/codegen/state_space_module.hpp): only <cmath> (std::tanh,
// std::isfinite), no heap, exceptions, stdio or static state; round-trip constants;
// deterministic with a data hash.
//
// Generated API for name "ds" (T = double or float):
//   struct ds_params;  extern const ds_params ds_default_params;   (K, De'P, weights, bounds ...)
//   struct ds_state { T w1[], w2[], theta[8], umy, uf; };           caller-owned
//   struct ds_measurements { T theta, omega, relative_rate, eta, eta_rate; };
//   struct ds_reference { T yd, yd_rate, yd_accel; };
//   struct ds_outputs { T umy, uf; };
//   void ds_init(const ds_params&, ds_state&);  void ds_reset(...);
//   ds_status ds_step(const ds_params&, ds_state&, const ds_measurements&, const ds_reference&,
//                     ds_outputs&);
// In double, with -ffp-contract=off, ds_step performs controller_step's operations in its order,
// so the outputs are identical (the tests check it bit for bit). A non-finite input or result
// leaves the state unchanged and outputs the last applied voltages.
#pragma once

#include "kestrel/codegen/state_space_module.hpp"
#include "kestrel/dualstage/controller.hpp"

namespace kestrel::dualstage {

// options.output_min/max are ignored (the amplifier limits of the model are used).
codegen::GeneratedModule generate_controller_module(const ControllerModel& model,
                                                    const codegen::ModuleOptions& options);

}  // namespace kestrel::dualstage
