"""Planner prototypes the benchmarks still measure against (bench/README.md, "Prototypes")."""
