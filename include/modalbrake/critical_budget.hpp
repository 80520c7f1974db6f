#pragma once
/// The work one critical-joint plan may do (critical_stop.hpp), fixed at construction, so
/// that its worst case is bounded whatever the state: most of the plan time is the ramp
/// LPs, each a dense simplex of at most max_rows x dofs whose pivots cost about the same,
/// so a count of LP solves and one of pivots bound it. Where a plan needs more, the search
/// stops there and returns the best stop found so far (or the direct stop), flagged
/// kWorkBudgetExhausted (brake_io.hpp).

namespace modalbrake {

struct CriticalBudget {
  /// LP solves per plan: about twice the most that 1000 random 7-joint Panda states need
  /// (bench/work_budget.py; its figures are in docs/results.md).
  int lp_solves = 100;
  /// Simplex pivots per plan, over all its LPs: five times the most that random Panda
  /// states need; on random limits a few 7-joint states in a hundred need more, and the
  /// cut keeps 99 % of their attainment (tests/cpp/test_critical.cpp), where half the
  /// budget loses more.
  int pivots = 1000;
};

}  // namespace modalbrake
