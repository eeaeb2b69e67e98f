"""Per-axle health for /diagnostics: OK, WARN (creep near the barrier, torque clipped, or a command
late in real-time mode), ERROR (skid).

A numpy-only core shared by the plant node and the reference runner, so both publish the
same /diagnostics: `update` is called once per control step with the truth of t_k and returns
the entries to publish when a level changed or every `period_steps` steps, else None.
"""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np

from hhel_msgs_py.convert import (
    DIAGNOSTIC_ERROR,
    DIAGNOSTIC_OK,
    DIAGNOSTIC_WARN,
    AxleDiagnostic,
)
from hhel_plant.locomotive import Truth

DIAGNOSTICS_PERIOD = 100
"""Default number of control steps between two /diagnostics without a level change."""
SKID_MARGIN = 0.1
"""Default creep above v_opt [m/s] reported as a skid (ERROR)."""

REASONS = {DIAGNOSTIC_OK: "ok", DIAGNOSTIC_WARN: "creep near the barrier, torque saturated or command late",
           DIAGNOSTIC_ERROR: "skid"}


class HealthMonitor:
    """Levels of every axle from the true creep speed v_s [m/s] against v_opt [m/s] and saturation."""

    def __init__(self, axle_count: int, warn_margin: float, skid_margin: float = SKID_MARGIN,
                 period_steps: int = DIAGNOSTICS_PERIOD) -> None:
        """warn_margin, skid_margin [m/s] above v_opt; period_steps >= 1."""
        if not 0 <= warn_margin < skid_margin:
            raise ValueError(f"need 0 <= warn margin ({warn_margin}) < skid margin ({skid_margin}) [m/s]")
        if period_steps < 1:
            raise ValueError(f"diagnostics period must be >= 1 step, got {period_steps}")
        self.warn_margin, self.skid_margin, self.period_steps = warn_margin, skid_margin, period_steps
        self.levels = [DIAGNOSTIC_OK] * axle_count
        self.saturated_periods = np.zeros(axle_count, dtype=int)
        self.last_saturated = np.zeros(axle_count, dtype=bool)
        self.late_commands = np.zeros(axle_count, dtype=int)
        self.last_late = np.zeros(axle_count, dtype=bool)

    def record_saturation(self, saturated: np.ndarray) -> None:
        """(A,) bool: which axles' commands the motor limits clipped over the last period."""
        self.saturated_periods += saturated
        self.last_saturated = np.asarray(saturated, dtype=bool)

    def record_late(self, late: np.ndarray) -> None:
        """(A,) bool: which axles' commands missed the last period's deadline (real-time mode)."""
        self.late_commands += late
        self.last_late = np.asarray(late, dtype=bool)

    def update(self, step: int, truth: Truth) -> list[AxleDiagnostic] | None:
        """The entries to publish at step k, or None when nothing changed and none is due."""
        levels = []
        for i, creep in enumerate(truth.creep_speed):
            if creep > truth.optimal_creep_speed[i] + self.skid_margin:
                levels.append(DIAGNOSTIC_ERROR)
            elif creep > truth.optimal_creep_speed[i] + self.warn_margin or self.last_saturated[i] or self.last_late[i]:
                levels.append(DIAGNOSTIC_WARN)
            else:
                levels.append(DIAGNOSTIC_OK)
        if levels == self.levels and step % self.period_steps != 0:
            return None
        self.levels = levels
        return self.entries(truth)

    def entries(self, truth: Truth, errors: Mapping[int, str] | None = None) -> list[AxleDiagnostic]:
        """One entry per axle at the current levels; `errors` (axle -> reason) forces ERROR."""
        entries = []
        for i, level in enumerate(self.levels):
            axle = i + 1
            reason = (errors or {}).get(axle)
            values = (
                ("creep_speed", repr(float(truth.creep_speed[i]))),
                ("mu", repr(float(truth.adhesion[i]))),
                ("saturated_periods", str(int(self.saturated_periods[i]))),
                ("late_commands", str(int(self.late_commands[i]))),
            )
            if reason:
                entries.append(AxleDiagnostic(axle, DIAGNOSTIC_ERROR, reason, values))
            else:
                entries.append(AxleDiagnostic(axle, level, REASONS[level], values))
        return entries
