"""The ideal damper's rated force in the results: how much of a run the limit shaped.

The limit itself is written once, in the compiled kernel :func:`twin.plant.dampers.ideal_damper_force`
(IdealDamper.force, the engines' tick twin.engine.tick); :class:`twin.engine.jobs.FrfJob` carries it
(``force_limit``). Here only its use is counted from an FRF's points: a point whose peak damper force over
its evaluation window reaches the limit (within a relative 1e-9, the kernel returns the limit itself)
was shaped by it.
"""

from __future__ import annotations

import numpy as np

__all__ = ["AT_LIMIT_TOLERANCE", "at_limit", "limited_points", "force_limit_summary", "rated_force_check",
           "rated_force_warning"]

#: Relative margin under the limit at which a peak force counts as at the limit (the kernel returns the
#: limit exactly; the log adds nothing for the ideal damper, whose slots have no oil damper).
AT_LIMIT_TOLERANCE = 1e-9


def at_limit(forces, force_limit: float | None) -> np.ndarray:
    """Returns, for each force [N], whether |force| is at the limit (all False without one)."""
    forces = np.abs(np.asarray(forces, dtype=float))
    if force_limit is None:
        return np.zeros(forces.shape, dtype=bool)
    return forces >= force_limit * (1.0 - AT_LIMIT_TOLERANCE)


def limited_points(result, force_limit: float | None) -> int:
    """Returns how many grid points of an FrfResult reached the limit with their peak damper force."""
    return int(np.count_nonzero(at_limit(result.column("damper_force_peak_n"), force_limit)))


def force_limit_summary(job, result) -> dict:
    """Returns the summary keys of the limit (twin frf's summary.json): the limit [N] (None: none) and the
    grid points whose peak force reached it."""
    return {"force_limit_n": job.force_limit, "force_limited_points": limited_points(result, job.force_limit)}


def rated_force_check(max_force: float, rated_force: float) -> dict:
    """Returns the summary keys of the device's rating (twin frf's and twin run's summary.json): the rated force
    checked [N] (``tmd.rated_force``: 40 N for the prototype, the design file's own, the wolgograd unit's) and
    whether the largest damper force [N] of the run is above it."""
    return {"rated_force_n": rated_force, "damper_force_exceeds_rated_force": bool(max_force > rated_force)}


def rated_force_warning(max_force: float, rated_force: float, where: str = "") -> str | None:
    """Returns the warning line of a run whose largest damper force [N] is above the device's rated force [N]
    (``where``: e.g. ' at 2.86 Hz'), None when it is not."""
    if not max_force > rated_force:
        return None
    return (f"warning: the damper force reaches {max_force:.4g} N{where}, {max_force / rated_force:.3g} x the "
            f"device's rated force {rated_force:.4g} N (tmd.rated_force); the damper cannot give it (the ideal damper "
            "is unlimited unless its force limit is 'rated')")
