#pragma once
/// Eigen types of the core, fixed-size for a compile-time DoF count `N`, or dynamic
/// (`N = Eigen::Dynamic`): sized once at construction, up to `kMaxDynamicDofs` joints.
/// Dynamic types have a fixed *maximum* size, so their storage lives inside the object
/// and nothing in the hot path (Eigen's temporaries included) touches the heap.
#include <stdexcept>
#include <string>

#include <Eigen/Core>

namespace modalbrake {

using Index = Eigen::Index;
constexpr int Dynamic = Eigen::Dynamic;

/// Largest DoF count of the dynamic instantiation (serial arms have <= 7; humanoid
/// limbs and mobile manipulators fit too).
constexpr int kMaxDynamicDofs = 16;

/// Compile-time maximum of `k * N` rows: k N if fixed, k kMaxDynamicDofs if dynamic.
template <int N, int k>
constexpr int max_rows = (N == Eigen::Dynamic ? kMaxDynamicDofs : N) * k;

/// Number of rows `k * N` known at compile time, or dynamic.
template <int N, int k>
constexpr int times = (N == Eigen::Dynamic) ? Eigen::Dynamic : k * N;

template <int N>
using Vector = Eigen::Matrix<double, N, 1, Eigen::ColMajor, max_rows<N, 1>, 1>;
template <int N>
using Matrix = Eigen::Matrix<double, N, N, Eigen::ColMajor, max_rows<N, 1>, max_rows<N, 1>>;

/// Checks a DoF count at construction (not real-time: may throw std::invalid_argument).
template <int N>
inline Index checked_dofs(Index dofs) {
  if (dofs < 0 || dofs > max_rows<N, 1> || (N != Eigen::Dynamic && dofs != N))
    throw std::invalid_argument("modalbrake: " + std::to_string(dofs) + " DoF, expected " +
                                (N != Eigen::Dynamic ? std::to_string(N)
                                                     : "at most " + std::to_string(max_rows<N, 1>)));
  return dofs;
}

}  // namespace modalbrake
