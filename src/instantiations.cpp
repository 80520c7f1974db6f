// Explicit instantiations of the common DoF counts, so users' builds stay fast.
#include "modalbrake/instantiations.hpp"

namespace modalbrake {
#define MODALBRAKE_INSTANTIATE(N)            \
  template class ModalDecomposition<N>;      \
  template class ModalLimitsCalculator<N>; \
  template class ModalPlanner<N>;          \
  template class DirectPlanner<N>;          \
  template class CriticalPlanner<N>;
MODALBRAKE_FOR_EACH_DOF(MODALBRAKE_INSTANTIATE)
#undef MODALBRAKE_INSTANTIATE
}  // namespace modalbrake
