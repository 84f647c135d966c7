"""The two-phase fluid: phase-field Cahn-Hilliard with Stokes / Navier-Stokes, monolithic steps.

`forms` holds the pure-UFL weak forms, `solver` the monolithic (c, μ, u, p) step and the coupler
face, `observables` the contact-line and drop measurements, `driver` the rigid-wall time loop that
`soft-wetting run` calls.
"""
