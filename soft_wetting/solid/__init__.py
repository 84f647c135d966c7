"""The soft wall: an incompressible Kelvin–Voigt (or elastic) layer with solid surface tension.

- `forms`: pure UFL (constitutive law, axisymmetric/planar operators, γ_s terms, tractions);
- `kelvin_voigt.KelvinVoigtLayer`: lab-frame time stepping (BE/BDF2) and the coupler face;
- `comoving.ComovingRidge`: the steady ridge under a moving load, one solve in the co-moving frame;
- `translating.TranslatingLayer`: time stepping on the translating reference (the frame moves at
  V_f, material enters upstream; d transported by SUPG), the coupler face of a moving frame;
- `scene`: Scene → `SolidParameters` (the coupled wall and the solid-only layer alike), the
  prescribed load and its layer mesh;
- `observables`: H(s), ridge height/lag, rotation φ = −∂H/∂s;
- `output`: the VTX writer and the ridge-profile figure;
- `layer_mesh`: a graded structured layer mesh with the project's facet tags;
- `linear_solver`: the factorise-once direct solve;
- `driver`: the solid-only time-loop stepper and `run` (`soft-wetting run`).

Heavy imports (dolfinx) happen in the submodules, not here.
"""
