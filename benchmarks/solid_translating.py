"""The Kelvin–Voigt layer on the translating reference: what the numbers in docs/solid.md rest on.

Paper parameters (α_s = 0.038, ε = 0.125ℓ), planar layer 8 h_s long, h = 0.1ℓ at the load.

* ``relax``: from rest at V_f = V = 0.3 with the load fixed in the frame, backward Euler at
  Δt = 0.5, 0.25, 0.125τ, against `ComovingRidge` on the same mesh: rms(H − H_co)/max H_co over the
  whole surface and over |ξ| ≤ 5ℓ, φ and H(0) relative differences at t = 4, 6, 8, 10τ; φ against
  `analytic.ridge.rotation`.
* ``carried``: a load fixed in the lab, creeping for 2τ, seen from a frame moving at V_f = 1,
  against the lab-frame `KelvinVoigtLayer` with the same scheme: rms of the profile difference
  (|ξ| ≤ 5ℓ), H(0) and the spurious φ of the frame, for BE and BDF2 at Δt = 0.1 … 0.0125τ.

    .venv/bin/python benchmarks/solid_translating.py [relax] [carried]
"""

from __future__ import annotations

import sys
import time

import soft_wetting._petsc  # noqa: F401

import numpy as np
from mpi4py import MPI

from soft_wetting.analytic import ridge
from soft_wetting.solid.comoving import ComovingRidge
from soft_wetting.solid.kelvin_voigt import KelvinVoigtLayer, LoadSpec, SolidParameters
from soft_wetting.solid.layer_mesh import LayerMeshSpec, build_layer_mesh
from soft_wetting.solid.observables import value_at
from soft_wetting.solid.translating import TranslatingLayer

ALPHA_S, EPS = 0.038, 0.125
H_S = 1.0 / ALPHA_S
LENGTH = 8.0 * H_S
CENTRE = 0.5 * LENGTH
COMM = MPI.COMM_WORLD


def say(*args) -> None:
    if COMM.rank == 0:
        print(*args, flush=True)


def layer(fine=(-1.0, 1.0), h=0.1):
    spec = LayerMeshSpec(kind="planar", thickness=H_S, length=LENGTH, fine_from=CENTRE + fine[0],
                         fine_to=CENTRE + fine[1], h_fine=h, h_coarse=4.0, depth_fine=1.0,
                         growth=1.2)
    return build_layer_mesh(spec, COMM)


def relax(V: float = 0.3) -> None:
    msh, tags = layer()
    load = LoadSpec(start=CENTRE, speed=V)
    steady = ComovingRidge(msh, tags, SolidParameters(), load)
    so = steady.solve()
    H_ref, s = steady.surface.values(steady.displacement), steady.surface.s
    window = np.abs(s - CENTRE) <= 5.0
    phi_model = ridge.rotation(V, ALPHA_S, EPS, 1.0)
    say(f"V = {V}: co-moving φ = {np.degrees(so.phi_rad):.4f}°, analytical "
        f"{np.degrees(phi_model):.4f}°")
    say("Δt/τ  t/τ  rms_all   rms_|ξ|≤5  Δφ/φ_co   ΔH0/H0_co  φ/φ_model−1  cpu[s]")
    for dt in (0.5, 0.25, 0.125):
        frame = TranslatingLayer(msh, tags, SolidParameters(), load, frame_velocity=V)
        t0 = time.process_time()
        for n in range(1, int(round(10.0 / dt)) + 1):
            frame.step(dt)
            if abs(n * dt - round(n * dt)) < 1e-9 and round(n * dt) in (4, 6, 8, 10):
                D = (frame.surface.values(frame.d_n) - H_ref) / H_ref.max()
                o = frame.observables()
                say(f"{dt:<5} {frame.t:4.0f}  {np.sqrt(np.mean(D**2)):.2e}  "
                    f"{np.sqrt(np.mean(D[window]**2)):.2e}   {o.phi_rad / so.phi_rad - 1:+.2e} "
                    f"{o.height_at_centre / so.height_at_centre - 1:+.2e}  "
                    f"{o.phi_rad / phi_model - 1:+.3%}   {time.process_time() - t0:.1f}")
        frame.destroy()
    steady.destroy()


def carried(V: float = 1.0, t_end: float = 2.0) -> None:
    msh, tags = layer(fine=(-1.0 - V * t_end, 1.0))
    xi = np.linspace(-5.0, 5.0, 201)
    load = LoadSpec(start=CENTRE, speed=0.0)
    say(f"load fixed in the lab, frame at V_f = {V}, t = {t_end}τ")
    say("scheme          Δt/τ     rms/H_max  H0 lab   H0 frame  φ lab[°]  φ frame[°]")
    for scheme in ("backward_euler", "bdf2"):
        for dt in (0.1, 0.05, 0.025, 0.0125):
            lab = KelvinVoigtLayer(msh, tags, SolidParameters(), load, scheme=scheme)
            frame = TranslatingLayer(msh, tags, SolidParameters(), load, frame_velocity=V,
                                     scheme=scheme)
            for _ in range(int(round(t_end / dt))):
                lab.step(dt)
                frame.step(dt)
            a = np.array([value_at(lab.surface.s, lab.surface.values(lab.d_n), CENTRE + x)
                          for x in xi])
            c = frame.load_centre_in_frame()
            b = np.array([value_at(frame.surface.s, frame.surface.values(frame.d_n), c + x)
                          for x in xi])
            ol, of = lab.observables(), frame.observables()
            say(f"{scheme:15} {dt:<8} {np.sqrt(np.mean((a - b) ** 2)) / a.max():.2e}   "
                f"{ol.height_at_centre:.5f}  {of.height_at_centre:.5f}   "
                f"{np.degrees(ol.phi_rad):+.3f}    {np.degrees(of.phi_rad):+.3f}")
            lab.destroy()
            frame.destroy()


if __name__ == "__main__":
    parts = sys.argv[1:] or ["relax", "carried"]
    if "relax" in parts:
        relax()
    if "carried" in parts:
        carried()
