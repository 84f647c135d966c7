"""Fake linear interface solvers with a known Dirichlet–Neumann fixed point.

Fake fluid: traction t = −F (v − g(t_{n+1})), F SPD (a viscous wall resistance, g an imposed
flow). Fake solid: v = C (t − k d_n), d_{n+1} = d_n + Δt v (a Kelvin–Voigt-like compliance with
memory). The composed map H(v) = J v + const has J = −C F, whose eigenvalues are −μ_i; the
contraction of plain Dirichlet–Neumann is ρ = max |μ_i|, tuned by scaling C. The coupler tests
check the schemes against this theory; the coupling benchmark counts iterations on the same pair.

The interface dofs are split over the ranks of a communicator (unevenly when n is odd); each fake
gathers the global vector for its matrix product, as a real module would assemble.
"""

from __future__ import annotations

import numpy as np
from mpi4py import MPI

from soft_wetting.errors import SolverError
from soft_wetting.fluid.timestep import contact_line_step_limit
from soft_wetting.io.timeloop import StepResult


class Layout:
    """Owned rows of an n-dof interface on this rank, and the gather of a distributed vector."""

    def __init__(self, n: int, comm: MPI.Comm) -> None:
        self.comm = comm
        blocks = np.array_split(np.arange(n), comm.size)
        self.rows = blocks[comm.rank]
        self.counts = [len(b) for b in blocks]
        self.n = n

    def gather(self, local: np.ndarray) -> np.ndarray:
        full = np.empty(self.n)
        self.comm.Allgatherv(np.ascontiguousarray(local, dtype=np.float64), [full, self.counts])
        return full

    def local(self, full: np.ndarray) -> np.ndarray:
        return full[self.rows].copy()


class FakeFluid:
    """t = −F(t_{n+1}) (v − g(t_{n+1})) on the owned rows; F drifts as (1 + drift·t).

    Keeps every interface input it read (`inputs`) and counts its advances, so that a test can
    compare iterates across rank counts and check that a failed step committed nothing.
    """

    def __init__(self, stiffness, forcing, layout: Layout, drift: float = 0.0) -> None:
        self.stiffness, self.forcing, self.layout, self.drift = stiffness, forcing, layout, drift
        self.time, self.dt = 0.0, 0.1
        self.inputs: list[np.ndarray] = []
        self.advances = 0
        self._velocity = self._traction = None

    def read(self, values: np.ndarray) -> None:
        self.inputs.append(np.array(values, copy=True))
        self._velocity = self.layout.gather(values)

    def solve(self) -> None:
        t = self.time + self.dt
        rows = self.layout.rows
        self._traction = -(1.0 + self.drift * t) * (
            self.stiffness[rows] @ (self._velocity - self.forcing(t)))

    def write(self) -> np.ndarray:
        return self._traction

    def poison(self) -> None:
        """Make the last traction non-finite (what a diverged module hands the coupler)."""
        self._traction = self._traction * np.nan

    def advance(self) -> None:
        self.time += self.dt
        self.advances += 1

    def save_state(self) -> dict:
        return {"time": self.time}

    def restore_state(self, state: dict) -> None:
        self.time = state["time"]


class FakeSolid:
    """v = C (t − k d_n) on the owned rows; d_{n+1} = d_n + Δt v."""

    def __init__(self, compliance, layout: Layout, memory: float = 1.0) -> None:
        self.compliance, self.layout, self.memory = compliance, layout, memory
        self.dt = 0.1
        self.displacement = np.zeros(layout.rows.size)
        self.velocity = np.zeros(layout.rows.size)
        self._traction = None
        self._solved = None

    def read(self, values: np.ndarray) -> None:
        self._traction = self.layout.gather(values)

    def solve(self) -> None:
        load = self._traction - self.memory * self.layout.gather(self.displacement)
        self._solved = self.compliance[self.layout.rows] @ load

    def write(self) -> np.ndarray:
        return self.velocity if self._solved is None else self._solved

    def advance(self) -> None:
        self.velocity = self._solved
        self.displacement = self.displacement + self.dt * self._solved
        self._solved = None

    def save_state(self) -> dict:
        return {"d": self.displacement.copy(), "v": self.velocity.copy()}

    def restore_state(self, state: dict) -> None:
        self.displacement, self.velocity = state["d"].copy(), state["v"].copy()
        self._solved = None


def orthogonal(rng: np.random.Generator, n: int) -> np.ndarray:
    """A random orthogonal n × n matrix (QR of a Gaussian one)."""
    q, _ = np.linalg.qr(rng.normal(size=(n, n)))
    return q


def fake_pair(n: int, rho: float = 0.5, comm: MPI.Comm = MPI.COMM_WORLD, *, spectrum=None,
              symmetric: bool = True, memory: float = 1.0, drift: float = 0.0, seed: int = 0,
              forcing_frequency: float = 1.0):
    """Fluid and solid whose composed map has J = −C F with spectral radius ``rho``.

    ``symmetric``: C and F share eigenvectors, so J is symmetric with eigenvalues −``spectrum``
    (default ρ·geomspace(1, 0.05)); otherwise C has its own eigenvectors (J non-normal) and is
    scaled so that the spectral radius of C F is ρ. The imposed flow is g0 + g1 sin(ω t) with
    ω = ``forcing_frequency``. Returns (fluid, solid, mu) with mu = eig(C F).
    """
    rng = np.random.default_rng(seed)
    q = orthogonal(rng, n)
    fluid_eigs = np.geomspace(1.0, 2.0, n)
    stiffness = q @ np.diag(fluid_eigs) @ q.T
    if symmetric:
        mu = rho * np.geomspace(1.0, 0.05, n) if spectrum is None else np.asarray(spectrum, float)
        compliance = q @ np.diag(mu / fluid_eigs) @ q.T
    else:
        p = orthogonal(rng, n)
        compliance = p @ np.diag(np.geomspace(1.0, 0.1, n)) @ p.T
        compliance *= rho / np.max(np.abs(np.linalg.eigvals(compliance @ stiffness)))
        mu = np.linalg.eigvals(compliance @ stiffness)
    g0, g1 = rng.normal(size=n), rng.normal(size=n)

    def forcing(t: float) -> np.ndarray:
        return g0 + g1 * np.sin(forcing_frequency * t)

    layout = Layout(n, comm)
    return (FakeFluid(stiffness, forcing, layout, drift), FakeSolid(compliance, layout, memory),
            mu)


class CreepStepper:
    """x' = 1 − x by backward Euler: a time-loop `Stepper` with no dolfinx, whose step fails
    (like a solver's) when Δt exceeds `fail_above`; `fields` records the field-output times."""

    def __init__(self, fail_above: float = float("inf")):
        self.x, self.trial, self.fail_above, self.fields = 0.0, None, fail_above, []

    def try_step(self, t, dt):
        if dt > self.fail_above:
            raise SolverError(f"dt = {dt} too large for the toy")
        self.trial = (self.x + dt) / (1 + dt)
        return StepResult({"iterations": 1}, difficulty=0.2)

    def accept(self):
        self.x = self.trial

    def observables(self):
        return {"x": self.x}

    def save_state(self):
        return {"x": np.array(self.x)}

    def restore_state(self, state):
        self.x = float(state["x"])

    def write_fields(self, t):
        self.fields.append(t)


class StickSlipStepper(CreepStepper):
    """The creep toy with a contact line that sticks and slips: v_cl(t) alternates between
    `slow` and `fast` every `period` τ, and each trial step bounds the next by the contact-line
    rule at the accepted state's speed (`contact_line_step_limit`, lab frame) — as the coupled
    stepper does — so the loop's step control can be tested without dolfinx."""

    def __init__(self, c1: float, eps: float = 0.125, h_cl: float = 0.1, slow: float = 0.01,
                 fast: float = 2.0, period: float = 0.5):
        super().__init__()
        self.c1, self.eps, self.h_cl = c1, eps, h_cl
        self.slow, self.fast, self.period = slow, fast, period

    def speed(self, t: float) -> float:
        return self.fast if int(t / self.period + 1e-9) % 2 else self.slow

    def try_step(self, t, dt):
        result = super().try_step(t, dt)
        v = self.speed(t)
        result.dt_limit = contact_line_step_limit(v, v, self.eps, self.h_cl, self.c1)
        result.metrics.update(v_cl=v, contact_line_dt_limit=result.dt_limit)
        return result
