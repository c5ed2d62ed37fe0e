#include "kestrel/base/invalid_input.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <string>

#include "kestrel/base/format.hpp"

namespace kestrel {
namespace {

std::string message_of(void (*check)()) {
  try {
    check();
  } catch (const InvalidInput& e) {
    return e.what();
  }
  return "no exception";
}

TEST(RequireShape, NamesTheArgumentAndBothShapes) {
  EXPECT_NO_THROW(require_shape(Matrix::Zero(2, 3), 2, 3, "B"));
  EXPECT_EQ(message_of([] { require_shape(Matrix::Zero(2, 3), 3, 3, "B"); }),
            "B: expected 3 x 3, got 2 x 3");
  EXPECT_EQ(message_of([] { require_square(Matrix::Zero(2, 3), "A"); }),
            "A: expected a square matrix, got 2 x 3");
}

TEST(RequireFinite, NamesTheFirstBadEntry) {
  EXPECT_EQ(message_of([] {
              Matrix M = Matrix::Zero(3, 3);
              M(2, 1) = std::numeric_limits<double>::quiet_NaN();
              M(0, 2) = std::numeric_limits<double>::infinity();
              require_finite(M, "Q");
            }),
            "Q: entry (2, 1) is not finite (NaN or Inf)");
  EXPECT_EQ(message_of([] {
              ComplexMatrix M = ComplexMatrix::Zero(1, 2);
              M(0, 1) = Complex(0.0, std::numeric_limits<double>::infinity());
              require_finite(M, "H");
            }),
            "H: entry (0, 1) is not finite (NaN or Inf)");
}

TEST(RequireSymmetric, IsRelativeToTheMatrixScale) {
  Matrix M(2, 2);
  M << 1e20, 1e6, 1e6 + 1e-3, 1e20;  // asymmetry 1e-3 on entries of 1e20: symmetric enough
  EXPECT_NO_THROW(require_symmetric(M, "Q"));
  M << 1e-20, 1e-21, 0, 1e-20;  // tiny but not symmetric
  EXPECT_THROW(require_symmetric(M, "Q"), InvalidInput);
}

TEST(FormatDouble, ReadsBackExactly) {
  for (double x : {0.1, 1.0 / 3.0, 1e-300, -2.5e300, 123456789.0}) {
    EXPECT_EQ(std::stod(format_double(x)), x) << format_double(x);
  }
  EXPECT_EQ(format_double(0.1), "0.1");
  EXPECT_EQ(format_double(std::numeric_limits<double>::infinity()), "inf");
}

}  // namespace
}  // namespace kestrel
