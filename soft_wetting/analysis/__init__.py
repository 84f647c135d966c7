"""The analysis that the validation record (docs/) quotes, in the package so that it is tested.

- `wall_load`: where the fluid's load on the wall sits, how wide it is against the ideal T of
  MODEL §5.1, the ridge slope weighted by it (φ_w of MODEL §5.4 from the simulation's own
  forces), and the plane-strain model's rotations under that load instead of T (the P2
  traction behind the nodal forces, `analytic.ridge.rotations_under_load`);
- `material_frame`: the wall's material point under the contact line, where the linear model
  puts the load centre;
- `isoline`: φ_iso through the contact point over several distance windows;
- `ridge_profile`: the ridge H(ξ) against the plane-strain model;
- `solid_alone`: the solid module alone under the ideal moving traction, to separate the solid's
  discretisation error from the coupled run's;
- `steady_window`: late-time means of a run's metrics against the model.

Functions named after a quantity take numpy arrays (unit-tested on synthetic inputs); the ones
taking a `CoupledSoftWetting` only gather those arrays from it (and import dolfinx).
"""
