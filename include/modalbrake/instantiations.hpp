#pragma once
/// The DoF counts compiled once into the library (src/instantiations.cpp); other
/// counts still work from the headers. 3: the paper's study, 6: UR, 7: Panda, iiwa.
#include "modalbrake/modal.hpp"
#include "modalbrake/modal_limits.hpp"
#include "modalbrake/critical_stop.hpp"
#include "modalbrake/direct_stop.hpp"
#include "modalbrake/planner.hpp"

#define MODALBRAKE_FOR_EACH_DOF(X) X(3) X(6) X(7) X(Eigen::Dynamic)

#ifndef MODALBRAKE_NO_EXTERN_TEMPLATES
namespace modalbrake {
#define MODALBRAKE_EXTERN(N)                        \
  extern template class ModalDecomposition<N>;      \
  extern template class ModalLimitsCalculator<N>; \
  extern template class ModalPlanner<N>;       \
  extern template class DirectPlanner<N>;    \
  extern template class CriticalPlanner<N>;
MODALBRAKE_FOR_EACH_DOF(MODALBRAKE_EXTERN)
#undef MODALBRAKE_EXTERN
}  // namespace modalbrake
#endif
