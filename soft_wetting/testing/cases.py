"""Standard small scenes as `--set` overrides, so that tests and benchmarks name one definition.

Lengths are given in ℓ = γ_s/G0 and converted to the scene's SI metres with the paper's ℓ.
"""

from __future__ import annotations

ELL = 38e-6  # ℓ of the paper's materials (the defaults), the scene's SI unit of length

QUIET = ["output.fields_every=0", "output.figures=false", "output.checkpoint_every=0"]
"""No fields, figures or checkpoints: a run that only produces metrics."""


def tube(radius: float, thickness: float, length: float, h_cl: float, *, wall: float = 0.5,
         bulk: float = 1.5, refine: float = 0.75) -> list[str]:
    """A tube R × L with a wall of thickness h_s (all in ℓ); cells of ``h_cl`` at the contact line
    and along the meniscus within ``refine`` of it, ``wall`` along the wall, ``bulk`` elsewhere."""
    return [
        f"geometry.radius={radius * ELL!r}", f"geometry.wall_thickness={thickness * ELL!r}",
        f"geometry.length={length * ELL!r}",
        f"mesh.contact_line_size_over_ell={h_cl!r}", f"mesh.interface_size_over_ell={h_cl!r}",
        f"mesh.wall_size_over_ell={wall!r}", f"mesh.bulk_size_over_ell={bulk!r}",
        f"mesh.refine_radius_over_ell={refine!r}",
    ]


def fixed_step(dt: float) -> list[str]:
    """Fixed time steps of ``dt`` τ (no adaptivity: trajectories comparable step by step)."""
    return ["time.adaptive=false", f"time.dt_over_tau={dt!r}", f"time.dt_max_over_tau={dt!r}"]


TINY = [*tube(4.0, 4.0, 12.0, 0.125), *fixed_step(0.05), *QUIET]
"""A 4ℓ × 12ℓ tube with a 4ℓ wall (α_s ≈ 0.25), ε = 0.125ℓ resolved by one cell of 0.125ℓ at
the meniscus: coarse, but every module, the coupler and the mesh motion take part."""


def tiny_scene(*extra: str):
    """The tiny tube's scene, with further overrides."""
    from soft_wetting.config import load_scene

    return load_scene(overrides=[*TINY, *extra])


def long_tube(frame: str, speed: float, end: float, *, radius: float = 10.0,
              thickness: float = 5.0, h_cl: float = 0.1) -> list[str]:
    """The long-run tube of `benchmarks/long_run.py` (all lengths in ℓ): R × h_s, 0.1ℓ cells
    within 3ℓ of the contact line (and of its path in the lab frame), the wall graded away from
    it, and a tube just long enough for `validate`'s domain check in either frame (its 4 h_s
    and 3 V̄τ wake, `plan_cost`, plus 1ℓ of margin): in the lab the meniscus travels V̄·end
    through the refined band; in the translating frame it stays."""
    from soft_wetting.plan_cost import CLAMP_OVER_THICKNESS, WAKE_OVER_SPEED_TAU

    clamp = CLAMP_OVER_THICKNESS * thickness + 1.0
    wake = WAKE_OVER_SPEED_TAU * speed * min(end, 3.0)
    travel = speed * end if frame == "lab" else 0.0
    behind = clamp + max(wake - travel, 0.0)
    length = behind + travel + clamp
    return [*tube(radius, thickness, length, h_cl, wall=0.3, bulk=2.0, refine=3.0),
            f"geometry.meniscus_position={behind / length!r}", "mesh.wall_grading=0.1",
            f"mesh.refine_travel_over_ell={travel!r}", f"frame.kind={frame}",
            f"forcing.speed_ratio={speed!r}", f"time.end_time_over_tau={end!r}"]
