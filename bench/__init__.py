"""The benchmarks and the attainment study, run from the repository root as modules:
``PYTHONPATH=python python -m bench.NAME`` (bench/README.md)."""
