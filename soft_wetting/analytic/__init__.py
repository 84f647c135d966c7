"""Analytical plane-strain ridge model (MODEL.md §5) and the Cox-Voinov estimate (§6).

Pure numpy/scipy: importable without dolfinx.
"""
