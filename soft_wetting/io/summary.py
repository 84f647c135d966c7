"""The part of `summary.json` that every driver writes alike, so a sweep reads any run the same way.

Each driver adds its own physics (the ridge of a solid run, the rotations of a coupled one) after
these fields; a failed run gets its status, cause and checkpoint from `RunDirectory.write_failure`.
"""

from __future__ import annotations

from typing import Any

from soft_wetting.config.scales import derived_groups
from soft_wetting.config.schema import Scene


def run_summary(scene: Scene, driver: str, comm, loop: dict[str, Any] | None = None
                ) -> dict[str, Any]:
    """Which driver ran, on how many ranks, the scene's groups and SI scales, and (if given) how
    the shared time loop ended (`run_time_loop`'s status, steps, time, retries, wall time)."""
    g = derived_groups(scene)
    summary: dict[str, Any] = {
        "driver": driver, "ranks": comm.size,
        "speed_ratio": g.speed_ratio, "alpha_s": g.alpha_s, "eps_over_ell": g.eps_over_ell,
        "eta_ratio": g.eta_ratio, "capillary_number": g.capillary_number,
        "scales": {"ell_m": g.ell, "tau_s": g.tau, "v_ell_m_per_s": g.v_ell},
    }
    if loop is not None:
        summary.update(loop)
    return summary
