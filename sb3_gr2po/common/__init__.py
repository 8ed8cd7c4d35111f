"""Pieces shared by the algorithm, the export and the benchmarks."""
