"""The two-phase fluid: phase-field Cahn-Hilliard with Stokes / Navier-Stokes, monolithic steps.

The rooms every physics package has: `forms` (pure UFL weak forms), `solver` (the step object
`FluidSolver`: the monolithic (c, μ, u, p) step and the coupler face; `step_cache` keeps its
factorised linearised step), `scene` (Scene → coefficients, set-up and the built problem),
`observables` (contact line, angles, drops, the per-step `Observer`), `output` (VTX writers,
figures) and `driver` (the rigid-wall time-loop stepper and `run`). `timestep` holds the |Δc|
rule that the drivers share.
"""
