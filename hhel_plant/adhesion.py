"""Wheel-rail adhesion characteristic, eq (4) of the paper (the default `exponential` surface model;
the other, Polach's, is in hhel_plant/polach.py).

    mu(v_s) = c * exp(-a * v_s) - d * exp(-b * v_s)

with the creep speed v_s in m/s and a, b in s/m. The paper gives only the optimum of each
surface (Table 2: optimal creep speed v_opt and maximum adhesion mu_max), not a, b, c, d.
We take c = d, so that mu(0) = 0 (no creep, no adhesion force), and a fixed shape ratio
b/a = 1.2/0.54 = 2.222, the ratio of the dry-rail constants usually quoted for this very
form (a = 0.54, b = 1.2, c = d = 1), whose own maximum is 0.286, i.e. a dry rail. With both
fixed the fit is closed-form:

    d mu/d v_s = 0  <=>  a exp(-a v) = b exp(-b v)  <=>  v_opt = ln(b/a) / (b - a)
    a = ln(beta) / ((beta - 1) v_opt),  b = beta a,  c = d = mu_max / (exp(-a v_opt) - exp(-b v_opt))

For negative creep (braking, or a wheel driven backwards by the rail) the curve is
continued as an odd function, mu(-v) = -mu(v), so the adhesion force always opposes slip.
This law does not depend on the train speed: its v_opt and mu_max hold at every speed.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from hhel_plant.polach import PolachCurve

SHAPE_RATIO = 1.2 / 0.54
"""Default b/a: shape of the classic dry-rail constants of the exponential creep law."""


@dataclass(frozen=True)
class AdhesionCurve:
    """One rail surface's adhesion law mu(v_s); a, b in s/m, c, d dimensionless."""

    name: str
    a: float
    b: float
    c: float
    d: float

    def coefficient(self, creep_speed: np.ndarray | float) -> np.ndarray | float:
        """Adhesion coefficient mu [-] at creep speed v_s [m/s] (odd in v_s)."""
        magnitude = np.abs(creep_speed)
        mu = self.c * np.exp(-self.a * magnitude) - self.d * np.exp(-self.b * magnitude)
        return np.sign(creep_speed) * mu

    def slope(self, creep_speed: np.ndarray | float) -> np.ndarray | float:
        """d mu / d v_s [s/m] at creep speed v_s [m/s] (even in v_s)."""
        magnitude = np.abs(creep_speed)
        return -self.a * self.c * np.exp(-self.a * magnitude) + self.b * self.d * np.exp(-self.b * magnitude)

    @property
    def optimal_creep_speed(self) -> float:
        """Creep speed of the maximum, v_opt = ln(b d / (a c)) / (b - a) [m/s]."""
        return math.log(self.b * self.d / (self.a * self.c)) / (self.b - self.a)

    @property
    def max_adhesion(self) -> float:
        """Maximum adhesion coefficient mu_max [-]."""
        return float(self.coefficient(self.optimal_creep_speed))

    def optimum(self, vehicle_speed: float) -> tuple[float, float]:
        """(v_opt [m/s], mu_max [-]), the same at every train speed v_t [m/s]."""
        return self.optimal_creep_speed, self.max_adhesion

    def scaled(self, factor: float) -> AdhesionCurve:
        """The same curve with mu multiplied by `factor` (c and d scaled; v_opt unchanged)."""
        return AdhesionCurve(self.name, self.a, self.b, self.c * factor, self.d * factor)


Curve = AdhesionCurve | PolachCurve
"""A rail surface's adhesion law: `coefficient(v_s)`, `optimum(v_t)`, `scaled(f)`, `name`."""


def fit_exponential_curve(
    name: str, optimal_creep_speed: float, max_adhesion: float, shape_ratio: float = SHAPE_RATIO
) -> AdhesionCurve:
    """Closed-form a, b, c = d whose maximum is (v_opt [m/s], mu_max [-]) for a given b/a."""
    if not optimal_creep_speed > 0 or not max_adhesion > 0 or not shape_ratio > 1:
        raise ValueError(
            f"surface {name!r}: need optimal_creep_speed > 0, max_adhesion > 0 and shape_ratio > 1, "
            f"got {optimal_creep_speed}, {max_adhesion}, {shape_ratio}"
        )
    try:
        a = math.log(shape_ratio) / ((shape_ratio - 1.0) * optimal_creep_speed)
        b = shape_ratio * a
        c = max_adhesion / (math.exp(-a * optimal_creep_speed) - math.exp(-b * optimal_creep_speed))
    except (ZeroDivisionError, OverflowError):
        a = b = c = math.inf
    if not all(math.isfinite(x) and x > 0 for x in (a, b, c)):
        raise ValueError(f"surface {name!r}: no finite exponential law peaks at ({optimal_creep_speed} m/s, "
                         f"{max_adhesion}) with b/a = {shape_ratio}")
    return AdhesionCurve(name=name, a=a, b=b, c=c, d=c)


class ContactLaws:
    """The adhesion laws under the axles during one control period, evaluated per model on arrays.

    Exponential axles use the closed form of AdhesionCurve.coefficient on the arrays a, b, c;
    Polach axles (indices `polach`, None if there are none; `only_polach` if that is every axle)
    take `polach_adhesion`; `adhesion` evaluates every axle. v_opt and mu_max of the exponential
    axles are computed once, and so are the negated rates -a, -b, -B the exponentials take.
    """

    def __init__(self, curves: tuple[Curve, ...]) -> None:
        self.curves = curves
        exponential = [isinstance(c, AdhesionCurve) for c in curves]
        self.a = np.array([c.a if e else 0.0 for c, e in zip(curves, exponential)])
        self.b = np.array([c.b if e else 0.0 for c, e in zip(curves, exponential)])
        self.c = np.array([c.c if e else 0.0 for c, e in zip(curves, exponential)])
        self._negative_a, self._negative_b = -self.a, -self.b
        self._fixed = [c.optimum(0.0) if e else None for c, e in zip(curves, exponential)]
        polach = [c for c in curves if isinstance(c, PolachCurve)]
        self.polach = np.flatnonzero(np.logical_not(exponential)) if polach else None
        self.only_polach = len(polach) == len(curves)
        if polach:
            p = [c.parameters for c in polach]
            self._negative_decay = -np.array([q.B for q in p])
            self._sliding = np.array([q.mu0 * (1.0 - q.A) for q in p])
            self._limit = np.array([q.mu0 * q.A for q in p])
            self._stiffness = np.array([c.stiffness for c in polach])
            self._min_speed = np.array([q.min_speed for q in p])
            self._k_a = np.array([q.k_a for q in p])
            self._k_s = np.array([q.k_s for q in p])
            self._gain = np.array([2.0 / math.pi * c.scale for c in polach])

    def adhesion(self, creep: np.ndarray, vehicle_speed: float) -> np.ndarray:
        """mu [-] per axle at creep speed v_s [m/s] (odd in v_s) and train speed v_t [m/s]."""
        magnitude = np.abs(creep)
        if self.only_polach:
            return self.polach_adhesion(creep, magnitude, vehicle_speed)
        mu = self.exponential_adhesion(creep, magnitude)
        if self.polach is not None:
            mu[self.polach] = self.polach_adhesion(creep[self.polach], magnitude[self.polach], vehicle_speed)
        return mu

    def exponential_adhesion(self, creep: np.ndarray, magnitude: np.ndarray) -> np.ndarray:
        """mu [-] of every axle by the exponential law at creep v_s [m/s], |v_s| = `magnitude`
        (meaningful on the exponential axles only)."""
        return np.sign(creep) * self.c * (np.exp(self._negative_a * magnitude) - np.exp(self._negative_b * magnitude))

    def polach_adhesion(self, creep: np.ndarray, magnitude: np.ndarray, vehicle_speed: float) -> np.ndarray:
        """mu [-] of the Polach axles (in index order) at their creep v_s [m/s], |v_s| = `magnitude`,
        and train speed v_t [m/s]."""
        friction = self._sliding * np.exp(self._negative_decay * magnitude) + self._limit
        eps = self._stiffness * magnitude / (np.maximum(abs(vehicle_speed), self._min_speed) * friction)
        y = self._k_a * eps
        return np.sign(creep) * self._gain * friction * (y / (1.0 + y * y) + np.arctan(self._k_s * eps))

    def optimum(self, vehicle_speed: float) -> tuple[np.ndarray, np.ndarray]:
        """(v_opt [m/s], mu_max [-]) per axle at train speed v_t [m/s]."""
        optima = [fixed or curve.optimum(vehicle_speed) for curve, fixed in zip(self.curves, self._fixed)]
        return np.array([o[0] for o in optima]), np.array([o[1] for o in optima])
