"""Shared by the tests and the benchmarks: fake interface solvers and the standard small scenes.

Kept in the package (not under tests/) so that a benchmark measures exactly what a test checks.
`fakes` needs only numpy and mpi4py; `cases` only the scene loader.
"""
