"""Predictors: the first guess of the interface velocity in a new time step, from accepted steps.

A good guess is what makes Dirichlet–Neumann cheap here (MODEL §12: linear extrapolation plus
ω = 1 converged in 2–3 iterations). Each predictor keeps the accepted interface velocities it
needs, each with the Δt of the step that produced it, so a variable step size is handled:

* ``none``: zero velocity (no information, the wall at rest);
* ``constant``: the last accepted velocity;
* ``linear``: v_{n+1} ≈ v_n + (Δt_{n+1}/Δt_n)(v_n − v_{n−1}), constant until two values exist.
"""

from __future__ import annotations

from abc import ABC, abstractmethod

import numpy as np

__all__ = ["ConstantPredictor", "LinearPredictor", "NoPredictor", "Predictor", "make_predictor"]


class Predictor(ABC):
    """Keeps the last ``depth`` accepted interface velocities and their step sizes."""

    depth = 1

    def __init__(self) -> None:
        self._values: list[np.ndarray] = []
        self._dts: list[float] = []

    def record(self, values: np.ndarray, dt: float | None) -> None:
        """Store an accepted interface velocity; ``dt`` is the step that produced it (None: unknown,
        e.g. the initial state)."""
        self._values.append(np.array(values, dtype=np.float64, copy=True))
        self._dts.append(np.nan if dt is None else float(dt))
        del self._values[: -self.depth]
        del self._dts[: -self.depth]

    @abstractmethod
    def predict(self, dt: float | None) -> np.ndarray:
        """The guess for a step of size ``dt`` (None: the same size as the last step)."""

    def _latest(self) -> np.ndarray:
        if not self._values:
            raise RuntimeError("predictor has no accepted interface values yet; record() first")
        return self._values[-1]

    def save_state(self) -> dict[str, np.ndarray]:
        n_local = self._values[0].size if self._values else 0
        return {"values": np.array(self._values).reshape(len(self._values), n_local),
                "dts": np.array(self._dts, dtype=np.float64)}

    def restore_state(self, state: dict[str, np.ndarray]) -> None:
        self._values = [np.array(row, dtype=np.float64) for row in state["values"]]
        self._dts = [float(dt) for dt in state["dts"]]


class NoPredictor(Predictor):
    """Start every step from zero velocity."""

    def predict(self, dt: float | None) -> np.ndarray:
        return np.zeros_like(self._latest())


class ConstantPredictor(Predictor):
    """Start every step from the last accepted velocity."""

    def predict(self, dt: float | None) -> np.ndarray:
        return self._latest().copy()


class LinearPredictor(Predictor):
    """Linear extrapolation through the last two accepted velocities, aware of Δt changes."""

    depth = 2

    def predict(self, dt: float | None) -> np.ndarray:
        latest = self._latest()
        if len(self._values) < 2 or not np.isfinite(self._dts[-1]):
            return latest.copy()
        ratio = 1.0 if dt is None else float(dt) / self._dts[-1]
        return latest + ratio * (latest - self._values[-2])


_PREDICTORS = {"none": NoPredictor, "constant": ConstantPredictor, "linear": LinearPredictor}


def make_predictor(name: str) -> Predictor:
    """The predictor called ``name`` in the scene's ``[coupling] predictor``."""
    try:
        return _PREDICTORS[name]()
    except KeyError:
        choices = sorted(_PREDICTORS)
        raise ValueError(f"unknown predictor {name!r}; choose one of {choices}") from None
