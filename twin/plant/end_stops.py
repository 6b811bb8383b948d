"""The MR-STMD's end stops: elastomer buffers at the ends of the mass's travel, and what a run's contacts with them
amount to.

The mass meets a buffer at x_d = +travel (above) or -travel (below). A buffer is a spring with damping in
parallel, pressed only (it is not bonded to the mass, so it never pulls), in the way of the stop springs of
OpenFAST's structural control module (StrucCtrl: stops at StC_X_PSP / StC_X_NSP with stiffness StC_X_KS and
damping StC_X_CS; OpenFAST documentation, "Structural Control (StC)", input file and theory manual). In the
damper's sign convention (+f on the deck, -f on the mass) the force of the stops is

    f_stop = max(0, k_s (x_d - travel) + c_s xdot_d)    for x_d > +travel,
    f_stop = min(0, k_s (x_d + travel) + c_s xdot_d)    for x_d < -travel,
    f_stop = 0                                          in between,

the one-sided Kelvin-Voigt contact (K H Hunt and F R E Crossley 1975, "Coefficient of restitution interpreted as
damping in vibroimpact", J. Appl. Mech. 42(2), 440-445, discuss its restitution and the force's jump at impact).
The device's stiffness and damping of its buffers are given relative to the device itself
(``TmdParameters.stop_stiffness_ratio``, ``stop_damping_ratio``), so they scale with a design for another bridge:
k_s = ratio x k2 and c_s = 2 zeta_s sqrt(k_s m2). The force is explicit (it is evaluated at the start of every
physics step, from the state there, and held over it, as the damper's); its contact frequency sqrt(k_s / m2)
times the step is bounded (``TmdParameters.check_stop_timestep``) so that the explicit step stays stable and
resolves a contact with enough steps.

Every engine (the compiled tick, the batch engine, the Python loop, the modal model) applies :func:`end_stop_force`
and records it (``Record.stop_force``); :func:`contact_measures` reduces a record to what the outputs report.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

__all__ = ["end_stop_force", "contact_measures"]


@njit(cache=True, nogil=True, error_model="numpy")
def end_stop_force(stroke: float, stroke_velocity: float, travel: float, stiffness: float,
                   damping: float) -> float:  # pragma: no cover - compiled
    """The end stops' force f_stop [N] (module docstring; +f on the deck, -f on the mass) at the stroke x_d [m] and
    its velocity [m/s], the buffers at +-``travel`` [m] with ``stiffness`` k_s [N/m] and ``damping`` c_s [N s/m];
    0 where the stroke is inside the travel or k_s is 0 (no stops)."""
    if stiffness == 0.0:
        return 0.0
    if stroke > travel:
        force = stiffness * (stroke - travel) + damping * stroke_velocity
        return force if force > 0.0 else 0.0
    if stroke < -travel:
        force = stiffness * (stroke + travel) + damping * stroke_velocity
        return force if force < 0.0 else 0.0
    return 0.0


def contact_measures(stroke, stop_force, travel: float, timestep: float, stroke_velocity=None) -> dict:
    """What the contacts with the end stops amount to over samples of the stroke x_d [m], its velocity [m/s] and
    the stops' force [N] (one per physics step of ``timestep`` [s], the force held over the step):

    * ``stop_contacts``: the number of contacts (each entry of |x_d| beyond the travel, a contact already under way
      at the first sample counted);
    * ``stop_contact_time_s``: the time beyond the travel [s];
    * ``stop_force_peak_n``: the largest |f_stop| [N];
    * ``stop_dissipated_energy_j``: the work the stops took from the MR-STMD [J], the sum over the steps of f_stop h
      times the step's mean velocity (xdot_d at its start and at the next sample's; the last step's at its start),
      the work of a force held over a step (the buffers' spring returns what it stored, so over whole contacts this
      is what their damping dissipated; a contact under way at the end still holds its spring's energy,
      0.5 k_s (|x_d| - travel)^2, counted here); NaN without ``stroke_velocity``.
    """
    stroke = np.asarray(stroke, dtype=float)
    stop_force = np.asarray(stop_force, dtype=float)
    if stroke.size == 0:
        return {"stop_contacts": 0, "stop_contact_time_s": 0.0, "stop_force_peak_n": 0.0,
                "stop_dissipated_energy_j": 0.0}
    beyond = np.abs(stroke) > travel
    entries = int(np.count_nonzero(beyond[1:] & ~beyond[:-1])) + int(beyond[0])
    work = math.nan
    if stroke_velocity is not None:
        velocity = np.asarray(stroke_velocity, dtype=float)
        mean = np.append(0.5 * (velocity[:-1] + velocity[1:]), velocity[-1])
        work = float(np.sum(stop_force * mean) * timestep)
    return {"stop_contacts": entries, "stop_contact_time_s": float(np.count_nonzero(beyond) * timestep),
            "stop_force_peak_n": float(np.max(np.abs(stop_force))), "stop_dissipated_energy_j": work}
