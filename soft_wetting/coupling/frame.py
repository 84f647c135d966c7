"""The frame of the coupled run: where the mesh is along the tube, and how fast it moves.

In the lab frame (`frame.kind = "lab"`) the mesh stays put and the meniscus travels through it. In
the translating frame the mesh moves along +z at V_f(t) (MODEL §4 "Frame choice", §13 "Frame
velocity"); a mesh point ζ is the lab point z = ζ + X_f with X_f = ∫V_f dt. V_f is chosen from
accepted states only and held constant within a step and its coupling iterations: it enters only
advection terms (the solid's transport, the wall velocity −V_f, the inflow profile), so a lagged
V_f keeps each step linear and leaves the Dirichlet–Neumann contraction as it is.

* ``velocity = "mean"``: V_f = V̄. On average the meniscus moves at V̄ (the imposed flux), so it
  stays in the mesh up to its stick-slip excursions, and the solid's matrix never changes.
* ``velocity = "contact_line"``: V_f = ṽ + (ζ_cl − ζ_home)/T, with ṽ the contact-line speed
  smoothed over T (dṽ/dt = (v_cl − ṽ)/T, v_cl in the lab) and ζ_home where the meniscus started in
  the mesh. The drift e = ζ_cl − ζ_home then obeys de/dt = (v_cl − ṽ) − e/T: a constant v_cl is
  followed without offset, and a slip at speed Δv moves the contact line through the mesh by at
  most ~Δv·T before the frame catches up. With T short against a stick-slip period the contact
  line stays near home and its speed through the material (what the step rule must resolve) is
  what remains; the solid refactorises every step (V_f changes).

The object is the one source of (X_f, V_f) for the system; the solid's own `frame_position` is
the same sum over accepted steps, and the state is checkpointed with the run.
"""

from __future__ import annotations

import math

from soft_wetting.errors import SolverError

FRAME_VELOCITIES = ("mean", "contact_line", "fixed")


class FrameMotion:
    """V_f for the next step and X_f of the accepted state (module docstring).

    ``mode``: "mean" (V_f = ``mean_speed``), "contact_line" (follows the contact line over
    ``follow_time``), or "fixed" (V_f = ``mean_speed`` whatever the scene's V̄: a test's frame,
    e.g. V_f = 0 to compare the translating solid with the lab-frame one). ``initial_speed``:
    the contact line's speed at the start, where V_f and ṽ of "contact_line" begin (None: V̄).
    """

    def __init__(self, mode: str, mean_speed: float, home: float, follow_time: float = 0.2,
                 initial_speed: float | None = None):
        if mode not in FRAME_VELOCITIES:
            raise ValueError(f"frame velocity {mode!r} not in {FRAME_VELOCITIES}")
        if not follow_time > 0:
            raise ValueError(f"follow_time must be positive, got {follow_time}")
        self.mode = mode
        self.mean_speed = float(mean_speed)
        self.follow_time = float(follow_time)
        self.home = float(home)
        # "contact_line" starts from the contact line's own speed where it is known (at rest
        # behind a reservoir that first takes up the flux); started at V̄ instead, the frame
        # would run ahead of a pinned contact line, which then crosses the mesh at −V̄ and the
        # contact-line step rule cuts the first steps to 0.1·h/V̄
        start = (self.mean_speed if mode != "contact_line" or initial_speed is None
                 else float(initial_speed))
        self._velocity = start
        self._last_velocity = math.nan  # the V_f of the last accepted step
        self._position = 0.0
        self._smoothed = start  # ṽ
        self._last: tuple[float, float] | None = None  # (t, lab z_cl) of the last accepted state

    @property
    def velocity(self) -> float:
        """V_f of the next step."""
        return self._velocity

    @property
    def last_velocity(self) -> float:
        """V_f of the last accepted step (NaN before the first): what moved the frame from the
        previous state to this one, as a metrics row reports it."""
        return self._last_velocity

    @property
    def position(self) -> float:
        """X_f of the accepted state: lab z = mesh ζ + X_f."""
        return self._position

    @property
    def smoothed_speed(self) -> float:
        """ṽ: the lab contact-line speed smoothed over the follow time ("contact_line" mode)."""
        return self._smoothed

    def start(self, t: float, z_cl_mesh: float) -> None:
        """The initial state's contact line (the first step's speed is measured from it)."""
        if math.isfinite(z_cl_mesh):
            self._last = (float(t), z_cl_mesh + self._position)

    def accepted(self, t: float, dt: float, z_cl_mesh: float) -> None:
        """Book an accepted step of Δt at the V_f it used; `z_cl_mesh` is the contact line's
        mesh coordinate at the new state t (NaN: not found, V_f is kept)."""
        self._position += self._velocity * dt
        self._last_velocity = self._velocity
        if self.mode != "contact_line":
            return
        if not math.isfinite(z_cl_mesh):
            return
        z_lab = z_cl_mesh + self._position
        if self._last is not None and t > self._last[0]:
            v_cl = (z_lab - self._last[1]) / (t - self._last[0])
            weight = min(1.0, dt / self.follow_time)  # implicit-enough: never overshoots
            self._smoothed += weight * (v_cl - self._smoothed)
        self._last = (t, z_lab)
        self._velocity = self._smoothed + (z_cl_mesh - self.home) / self.follow_time
        if not math.isfinite(self._velocity):
            raise SolverError(f"the frame velocity became {self._velocity} at t = {t:g} τ")

    def state(self) -> dict:
        return {"velocity": self._velocity, "last_velocity": self._last_velocity,
                "position": self._position,
                "smoothed": self._smoothed, "home": self.home,
                "last": [math.nan, math.nan] if self._last is None else list(self._last)}

    def restore(self, state: dict) -> None:
        self._velocity = float(state["velocity"])
        self._last_velocity = float(state["last_velocity"])
        self._position = float(state["position"])
        self._smoothed = float(state["smoothed"])
        self.home = float(state["home"])
        last = [float(x) for x in state["last"]]
        self._last = None if math.isnan(last[0]) else (last[0], last[1])
