"""Per-axle health for /diagnostics: OK, WARN (creep near the barrier, torque clipped, a command
late in real-time mode, rejected as not finite or ignored for its stamp), ERROR (skid, or the axle
in fail-safe: the reason names the node or publisher at fault).

A numpy-only core shared by the plant node and the reference runner, so both publish the
same /diagnostics: `update` is called once per control step with the truth of t_k and returns
the entries to publish when a level changed or every `period_steps` steps (one
DIAGNOSTICS_PERIOD of sim time by default), else None.

A late command holds its axle's WARN until the next periodic report: the level does not flip
with each period's command. Flipping, a graph late every other period published /diagnostics at
nearly every step (1359 in 3000 steps at 500 Hz), and each one cost the plant and its 16 readers
more than a step, so the lateness fed itself.
"""

from __future__ import annotations

import math
from collections.abc import Mapping

import numpy as np

from hhel_msgs_py.convert import (
    DIAGNOSTIC_ERROR,
    DIAGNOSTIC_OK,
    DIAGNOSTIC_WARN,
    AxleDiagnostic,
)
from hhel_plant.locomotive import Truth

DIAGNOSTICS_PERIOD = 1.0
"""Default sim time [s] between two /diagnostics without a level change: diagnostic_updater's
default period. Every report is a burst for the graph (the plant builds eight statuses, sixteen
cold-start nodes and the recorder take it): every 100 steps, a real-time run at 500 Hz was late
in the periods after it more often than in any others (docs/performance.md)."""
SKID_MARGIN = 0.1
"""Default creep above v_opt [m/s] reported as a skid (ERROR)."""

REASONS = {DIAGNOSTIC_OK: "ok", DIAGNOSTIC_WARN: "creep near the barrier, or a command saturated, late or refused",
           DIAGNOSTIC_ERROR: "skid"}
COUNTERS = ("saturated_periods", "late_commands", "rejected_commands", "ignored_commands", "fail_safe_periods")
"""Per-axle counts on /diagnostics: periods with the command clipped to the motor limits, commands
late (real-time mode), rejected (not finite), ignored (stale, future or repeated stamp, or from a
publisher other than the axle's commanding node), and periods under the fail-safe torque law."""


def diagnostics_steps(period: float, control_rate: float) -> int:
    """The control steps in a diagnostics period of `period` [s] at `control_rate` [Hz] (rounded);
    ValueError naming the parameter unless that is at least one step."""
    steps = period * control_rate
    if not (math.isfinite(steps) and steps >= 0.5):
        raise ValueError(f"parameter diagnostics_period: must be at least one control period "
                         f"({1.0 / control_rate:g} s), got {period} s")
    return round(steps)


class HealthMonitor:
    """Levels of every axle from the true creep speed v_s [m/s] against v_opt [m/s] and saturation."""

    def __init__(self, axle_count: int, warn_margin: float, skid_margin: float, period_steps: int) -> None:
        """warn_margin, skid_margin [m/s] above v_opt; period_steps >= 1."""
        if not 0 <= warn_margin < skid_margin:
            raise ValueError(f"need 0 <= warn margin ({warn_margin}) < skid margin ({skid_margin}) [m/s]")
        if period_steps < 1:
            raise ValueError(f"diagnostics period must be >= 1 step, got {period_steps}")
        self.warn_margin, self.skid_margin, self.period_steps = warn_margin, skid_margin, period_steps
        self.levels = [DIAGNOSTIC_OK] * axle_count
        self.counts = {name: np.zeros(axle_count, dtype=int) for name in COUNTERS}
        self.last_saturated = np.zeros(axle_count, dtype=bool)
        self.late_in_period = np.zeros(axle_count, dtype=bool)
        """Axles with a command late since the last periodic report."""
        self.refused = np.zeros(axle_count, dtype=bool)
        """Axles with a command rejected or ignored since the last update."""
        self.faults: dict[int, str] = {}
        """Axle -> why it is in fail-safe (ERROR until cleared)."""

    @property
    def saturated_periods(self) -> np.ndarray:
        """(A,) periods with the command clipped."""
        return self.counts["saturated_periods"]

    @property
    def late_commands(self) -> np.ndarray:
        """(A,) commands that missed their period (real-time mode)."""
        return self.counts["late_commands"]

    def record_saturation(self, saturated: np.ndarray) -> None:
        """(A,) bool: which axles' commands the motor limits clipped over the last period."""
        self.counts["saturated_periods"] += saturated
        self.last_saturated = np.asarray(saturated, dtype=bool)

    def record_late(self, late: np.ndarray) -> None:
        """(A,) bool: which axles' commands missed the last period's deadline (real-time mode)."""
        self.counts["late_commands"] += late
        self.late_in_period |= np.asarray(late, dtype=bool)

    def record_refused(self, axle: int, counter: str) -> None:
        """One command of `axle` (1-based) was rejected or ignored (`rejected_commands` or `ignored_commands`)."""
        self.counts[counter][axle - 1] += 1
        self.refused[axle - 1] = True

    def record_fail_safe(self, axles: list[int]) -> None:
        """The given axles (1-based) ran the last period under the fail-safe law."""
        for axle in axles:
            self.counts["fail_safe_periods"][axle - 1] += 1

    def update(self, step: int, truth: Truth) -> list[AxleDiagnostic] | None:
        """The entries to publish at step k, or None when nothing changed and none is due."""
        levels = []
        for i, creep in enumerate(np.abs(truth.creep_speed)):  # a slip in traction or a slide in braking
            if creep > truth.optimal_creep_speed[i] + self.skid_margin or i + 1 in self.faults:
                levels.append(DIAGNOSTIC_ERROR)
            elif (creep > truth.optimal_creep_speed[i] + self.warn_margin or self.last_saturated[i]
                  or self.late_in_period[i] or self.refused[i]):
                levels.append(DIAGNOSTIC_WARN)
            else:
                levels.append(DIAGNOSTIC_OK)
        self.refused[:] = False
        periodic = step % self.period_steps == 0
        if periodic:
            self.late_in_period[:] = False
        if levels == self.levels and not periodic:
            return None
        self.levels = levels
        return self.entries(truth, self.faults)

    def entries(self, truth: Truth, errors: Mapping[int, str] | None = None) -> list[AxleDiagnostic]:
        """One entry per axle at the current levels; `errors` (axle -> reason) forces ERROR."""
        entries = []
        for i, level in enumerate(self.levels):
            axle = i + 1
            reason = (errors or {}).get(axle)
            values = (
                ("creep_speed", repr(float(truth.creep_speed[i]))),
                ("mu", repr(float(truth.adhesion[i]))),
                *((name, str(int(self.counts[name][i]))) for name in COUNTERS),
            )
            if reason:
                entries.append(AxleDiagnostic(axle, DIAGNOSTIC_ERROR, reason, values))
            else:
                entries.append(AxleDiagnostic(axle, level, REASONS[level], values))
        return entries
