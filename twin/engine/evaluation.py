"""Evaluation of a steady-state cycle: stroke amplitude, equivalent stiffness and damping.

Two definitions, reported side by side (docs/model.md §6):

* the paper's energy definitions (17)/(18) applied to the simulated force-displacement loop
  (``controllers.closed_forms.loop_equivalent_stiffness`` / ``loop_equivalent_damping``);
* the first-harmonic (describing-function) coefficients k_1h, c_1h of the force against the
  fundamental of x_d.

They agree where no constraint is active; inside the constrained cases only the stiffnesses differ.
"""

from __future__ import annotations

import math

import numpy as np

from controllers.closed_forms import loop_equivalent_damping, loop_equivalent_stiffness

__all__ = ["cycle_measures", "CYCLE_MEASURES"]

CYCLE_MEASURES = ("first_harmonic_amplitude_m", "equivalent_stiffness", "equivalent_damping",
                  "first_harmonic_stiffness", "first_harmonic_damping")


def cycle_measures(time: np.ndarray, stroke: np.ndarray, force: np.ndarray, angular_frequency: float) -> dict:
    """Returns the measures of a steady-state window of whole excitation periods.

    Args:
      time: sample instants [s], uniform.
      stroke: x_d [m] at those instants.
      force: damper force [N] at those instants.
      angular_frequency: the excitation's omega [rad/s].

    Returns:
      dict keyed by CYCLE_MEASURES: X of x_d's fundamental [m]; k_equiv and c_equiv by the paper's
      definitions on the loop [N/m, N s/m]; k_1h and c_1h [N/m, N s/m]. NaN when x_d does not move.
    """
    if len(stroke) < 3 or not np.any(stroke):
        return dict.fromkeys(CYCLE_MEASURES, math.nan)
    omega_t = angular_frequency * (time - time[0])
    basis = np.column_stack([np.sin(omega_t), np.cos(omega_t)])
    (a, b), *_ = np.linalg.lstsq(basis, stroke, rcond=None)  # x_d = a sin + b cos = X sin(theta)
    amplitude = math.hypot(a, b)
    if amplitude == 0.0:
        return dict.fromkeys(CYCLE_MEASURES, math.nan)
    theta = omega_t + math.atan2(b, a)
    return {
        "first_harmonic_amplitude_m": amplitude,
        "equivalent_stiffness": loop_equivalent_stiffness(stroke, force),
        "equivalent_damping": loop_equivalent_damping(stroke, force, angular_frequency),
        "first_harmonic_stiffness": 2.0 * float(np.mean(force * np.sin(theta))) / amplitude,
        "first_harmonic_damping": 2.0 * float(np.mean(force * np.cos(theta))) / (angular_frequency * amplitude),
    }
