"""Does a reservoir-fed run rotate its meniscus as the wide tube it stands for? (pure numpy)

A run with `forcing.inlet = "reservoir"` records the inlet pressure p_in. The narrow meniscus is a
cap whose Laplace pressure balances it, so its angle from flat is φ_cap = asin(p_in R_s/(kγ))
(k = 2 axisymmetric, 1 planar). A meniscus across R_eff rotates at (A/m)(V̄ − v_cl), i.e.
4(V̄ − v_cl)/R_eff axisymmetric and 3(V̄ − v_cl)/R_eff planar (`fluid.reservoir`). Over windows
of the record this module sets the measured dφ_cap/dt beside that rate; their ratio is 1 where
the lumped spring is what the wide tube would be. φ_iso, measured at the contact line, is set
beside φ_cap too: the two differ by the contact line's own bending.
"""

from __future__ import annotations

import math

import numpy as np


def spring_windows(rows: list[dict[str, float]], radius: float, equivalent_radius: float,
                   speed: float, surface_tension: float, axisymmetric: bool,
                   windows: list[tuple[float, float]]) -> list[dict[str, float]]:
    """One row per window [a, b] (τ): the cap's rotation rate, the wide tube's rate at the
    window's mean contact-line speed (lab z_cl over the window), their ratio, and the means of
    φ_cap and φ_iso."""
    t = np.array([r["t_over_tau"] for r in rows], dtype=float)
    p = np.array([r["inlet_pressure"] for r in rows], dtype=float)
    z = np.array([r["z_cl"] for r in rows], dtype=float)
    phi_iso = np.radians([r["phi_iso_deg"] for r in rows])
    k, c = (2.0, 4.0) if axisymmetric else (1.0, 3.0)
    cap = np.arcsin(np.clip(p * radius / (k * surface_tension), -1.0, 1.0))
    out = []
    for a, b in windows:
        if not (t[0] <= a < b <= t[-1]):
            raise ValueError(f"window [{a:g}, {b:g}] τ is outside the record "
                             f"[{t[0]:g}, {t[-1]:g}] τ")
        v = (np.interp(b, t, z) - np.interp(a, t, z)) / (b - a)
        rate = (np.interp(b, t, cap) - np.interp(a, t, cap)) / (b - a)
        wide = c * (speed - v) / equivalent_radius
        inside = (t >= a) & (t <= b)
        out.append({"t_start_over_tau": a, "t_end_over_tau": b, "v_cl_mean": float(v),
                    "cap_rate_per_tau": float(rate), "wide_tube_rate_per_tau": float(wide),
                    "ratio": float(rate / wide) if wide != 0 else math.nan,
                    "phi_cap_deg_mean": float(np.degrees(np.mean(cap[inside]))),
                    "phi_iso_deg_mean": float(np.degrees(np.mean(phi_iso[inside])))})
    return out
