#include "kestrel/lti/norms.hpp"

#include <cmath>
#include <limits>
#include <sstream>

#include "kestrel/lti/analysis.hpp"
#include "kestrel/lti/gramians.hpp"
#include "kestrel/lti/interconnect.hpp"
#include "power_of_two_scaling.hpp"

namespace kestrel::lti {

namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();

// A positive number mantissa * 2^exponent whose exponent may lie outside the double range.
struct ScaledValue {
  double mantissa = 0.0;
  long exponent = 0;
};

// sqrt(a^2 + b^2) without leaving the scaled representation.
ScaledValue scaled_hypot(ScaledValue a, ScaledValue b) {
  if (a.mantissa == 0.0) return b;
  if (b.mantissa == 0.0) return a;
  if (a.exponent < b.exponent) std::swap(a, b);
  const long shift = std::max(b.exponent - a.exponent, -2000L);
  return {std::hypot(a.mantissa, std::ldexp(b.mantissa, static_cast<int>(shift))), a.exponent};
}

// "1.2e461": a decimal rendering of a value beyond the double range.
std::string decimal(ScaledValue v) {
  const double log10_value =
      std::log10(v.mantissa) + static_cast<double>(v.exponent) * std::log10(2.0);
  const double decade = std::floor(log10_value);
  std::ostringstream os;
  os.precision(3);
  os << std::pow(10.0, log10_value - decade) << "e" << static_cast<long>(decade);
  return os.str();
}

// The double v, or InvalidInput when v lies outside the normal double range: an overflowed
// norm would print as inf, an underflowed one as 0 or a subnormal with few digits.
double to_double(ScaledValue v) {
  if (v.mantissa == 0.0) return 0.0;
  const int e = std::ilogb(v.mantissa);
  const long total = static_cast<long>(e) + v.exponent;
  const double mantissa = std::ldexp(v.mantissa, -e);  // in [1, 2): 2^total fits iff <= 1023
  if (total > std::numeric_limits<double>::max_exponent - 1) {
    throw_invalid("sys", "the H2 norm " + decimal(v) + " overflows a double (largest 1.8e308)");
  }
  if (total < std::numeric_limits<double>::min_exponent - 1) {
    throw_invalid("sys",
                  "the H2 norm " + decimal(v) + " underflows a double (smallest normal 2.2e-308)");
  }
  return std::ldexp(mantissa, static_cast<int>(total));
}

// A system with the H2 norm of sys times 2^exponent, scaled so that the Lyapunov solve
// sees entries of order 1 (none of which changes the Gramian factor's accuracy):
//   time scaling (continuous): A -> A / 4^k gives ||G||_2 -> 2^k ||G||_2;
//   B -> B / 2^b, C -> C / 2^c give ||C (.) B||_2 -> 2^-(b+c) ||C (.) B||_2;
//   diagonal balancing of [A B; C 0] (powers of 2) leaves G(s) unchanged.
struct ScaledSystem {
  StateSpace system;
  long exponent = 0;  // ||G_sys||_2 (state part) = ||G_scaled||_2 * 2^exponent
};

ScaledSystem scale_for_h2(const StateSpace& sys) {
  long exponent = 0;
  Matrix A = sys.A();
  if (!sys.is_discrete()) {
    const int k = max_exponent(A) / 2;  // A / 4^k has entries in [2^-2, 2^2) at the largest
    A = scaled_by_power_of_two(A, -2 * k);
    exponent -= k;
  }
  const int b = max_exponent(sys.B()), c = max_exponent(sys.C());
  const StateSpace unit(A, scaled_by_power_of_two(sys.B(), -b), scaled_by_power_of_two(sys.C(), -c),
                        Matrix::Zero(sys.num_outputs(), sys.num_inputs()), sys.sample_time());
  exponent += static_cast<long>(b) + c;
  // Balancing may move weight between A and B, C; bring B and C back to unit entries.
  const StateSpace balanced = balance(unit).system;
  const int b2 = max_exponent(balanced.B()), c2 = max_exponent(balanced.C());
  exponent += static_cast<long>(b2) + c2;
  return {StateSpace(balanced.A(), scaled_by_power_of_two(balanced.B(), -b2),
                     scaled_by_power_of_two(balanced.C(), -c2), balanced.D(), sys.sample_time()),
          exponent};
}

}  // namespace

NormResult h2_norm(const StateSpace& sys) {
  NormResult result;
  const double norm_d = sys.D().stableNorm();
  if (!sys.is_discrete() && norm_d != 0.0) {
    // G(jw) -> D as w -> inf: the integral of ||G(jw)||_F^2 diverges.
    std::ostringstream os;
    os << "infinite: continuous-time feedthrough D != 0 (||D||_F = " << norm_d << ")";
    result.value = kInf;
    result.message = os.str();
    return result;
  }
  if (sys.is_static()) {
    result.value = sys.is_discrete() ? norm_d : 0.0;
    result.message = sys.is_discrete() ? "static gain: ||D||_F" : "static gain D = 0";
    return result;
  }
  const ScaledSystem scaled = scale_for_h2(sys);
  const GramianFactorResult rc = gramian_factor(scaled.system, GramianType::controllability);
  result.relative_residual = rc.relative_residual;
  result.seconds = rc.seconds;
  if (rc.status == Status::unstable) {
    // Name the pole of sys, not of the time-scaled system the solver saw.
    result.value = kInf;
    result.status = rc.status;
    result.message = unstable_pole(poles(sys), sys.is_discrete());
    if (result.message.empty()) result.message = rc.message;
    return result;
  }
  const double state_part = (rc.R * scaled.system.C().transpose()).stableNorm();
  // NaN fails every comparison: the test is written so that a NaN residual or factor fails it.
  if (!rc.ok() || !(rc.relative_residual <= kH2MaxRelativeResidual) || !std::isfinite(state_part)) {
    result.value = std::numeric_limits<double>::quiet_NaN();
    result.status = rc.ok() ? Status::ill_conditioned : rc.status;
    std::ostringstream os;
    os << "the Gramian factor is not reliable: " << rc.message << " (relative residual "
       << rc.relative_residual << ", accepted <= " << kH2MaxRelativeResidual << ")";
    result.message = os.str();
    return result;
  }
  // trace(C Wc C') = ||Rc C'||_F^2 with Wc = Rc' Rc; discrete adds trace(D D') = ||D||_F^2.
  ScaledValue value{state_part, scaled.exponent};
  if (sys.is_discrete()) value = scaled_hypot(value, {norm_d, 0});
  result.value = to_double(value);
  std::ostringstream os;
  os << "H2 norm from the controllability Gramian factor of the scaled, balanced system "
        "(Lyapunov relative residual "
     << rc.relative_residual << ")";
  result.message = os.str();
  return result;
}

}  // namespace kestrel::lti
