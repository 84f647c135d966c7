"""soft_wetting: a phase-field meniscus moving over a soft Kelvin-Voigt solid, in FEniCSx."""

__version__ = "0.1.0"
