// The matrix and scalar types of every Kestrel floor.
#pragma once

#include <Eigen/Dense>
#include <complex>

namespace kestrel {

using Matrix = Eigen::MatrixXd;
using Vector = Eigen::VectorXd;
using ComplexMatrix = Eigen::MatrixXcd;
using ComplexVector = Eigen::VectorXcd;
using Complex = std::complex<double>;
using Index = Eigen::Index;

}  // namespace kestrel
