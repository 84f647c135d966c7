"""The soft wall: an incompressible Kelvin–Voigt (or elastic) layer with solid surface tension.

- `forms`: pure UFL (constitutive law, axisymmetric/planar operators, γ_s terms, tractions);
- `kelvin_voigt.KelvinVoigtLayer`: lab-frame time stepping (BE/BDF2) and the coupler face;
- `comoving.ComovingRidge`: the steady ridge under a moving load, one solve in the co-moving frame;
- `observables`: H(s), ridge height/lag, rotation φ = −∂H/∂s;
- `layer_mesh`: a graded structured layer mesh with the project's facet tags;
- `driver.run`: the solid-only `soft-wetting run` (run directory, metrics, fields, figure).

Heavy imports (dolfinx) happen in the submodules, not here.
"""
