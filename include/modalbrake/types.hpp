#pragma once
/// Eigen types of the core, fixed-size for a compile-time DoF count `N` or dynamic
/// (`N = Eigen::Dynamic`, sized once when a planner object is constructed).
#include <Eigen/Core>

namespace modalbrake {

using Index = Eigen::Index;
constexpr int Dynamic = Eigen::Dynamic;

template <int N>
using Vector = Eigen::Matrix<double, N, 1>;
template <int N>
using Matrix = Eigen::Matrix<double, N, N>;

/// Number of rows `k * N` known at compile time, or dynamic.
template <int N, int k>
constexpr int times = (N == Eigen::Dynamic) ? Eigen::Dynamic : k * N;

}  // namespace modalbrake
