"""Wall times of the 'your own bridge' commands, one run each; the machine may be shared (the load
average is printed before and after).

    python benchmarks/bench_bridge.py

* ``twin design`` of the footbridge (2.1 Hz, 28 t, zeta1 0.5 %, mu = 2 %), with and without the damped
  structure's numerical optimum;
* the designed passive TMD's FRF on the twin (``twin frf --design``, the default 241-point grid) and its
  maximum against the design's prediction;
* C2 at gain 0.7 on the footbridge (1.8-2.4 Hz at 0.05 Hz);
* ``twin frf --bridge wolgograd --controller passive`` at 0.01 Hz (18 points), against the closed form.
"""

from __future__ import annotations

import os
import time

import numpy as np


def _timed(label, function):
    start = time.perf_counter()
    value = function()
    print(f"{label}: {time.perf_counter() - start:.2f} s")
    return value


def main() -> None:
    from twin.studies.design import design_tmd, passive_response
    from twin.engine.jobs import FrfJob, run_frf
    from twin.plant.parameters import available_workers, bridge_from_values

    print(f"load average {os.getloadavg()}, {available_workers()} cores")
    bridge = bridge_from_values("footbridge", 28000.0, 2.1, None, 0.005)
    _timed("twin design (Den Hartog + closed-form maxima)", lambda: design_tmd(bridge, 0.02, damped_optimum=False))
    design = _timed("twin design with the damped-structure optimum", lambda: design_tmd(bridge, 0.02))
    workers = min(2, available_workers())
    passive = _timed(f"FRF, designed passive TMD, 241 points, {workers} workers",
                     lambda: run_frf(FrfJob(bridge=bridge, tmd=design.tmd, workers=workers), progress=False))
    print(f"  max X1 k1/Fw {passive.maximum.amplitude_ratio:.5f} at {passive.maximum.frequency_hz:.4f} Hz; "
          f"predicted {design.values['expected_max_amplitude_ratio']:.5f} at {design.values['frequency_at_max_hz']:.4f} Hz")
    c2 = _timed("FRF, C2 gain 0.7, 1.8-2.4 Hz at 0.05 Hz",
                lambda: run_frf(FrfJob(bridge=bridge, tmd=design.tmd, controller="C2", damping_gain=0.7, fmin=1.8,
                                       fmax=2.4, df=0.05, residual_force=0.05 * design.tmd.rated_force,
                                       workers=workers), progress=False))
    print(f"  C2 max {c2.maximum.amplitude_ratio:.4f} against passive {passive.maximum.amplitude_ratio:.4f}")
    job = FrfJob(bridge="wolgograd", controller="passive", df=0.01, workers=workers)
    wolgograd = _timed("FRF, wolgograd passive, 18 points", lambda: run_frf(job, progress=False))
    f = wolgograd.column("frequency_hz")
    deck, _ = passive_response(f, job.bridge_parameters, job.tmd.moving_mass, job.tmd.spring_stiffness,
                               job.passive_damping)
    error = np.max(np.abs(wolgograd.column("amplitude_ratio") / (np.abs(deck) * job.bridge_parameters.modal_stiffness) - 1))
    print(f"  largest relative difference from the closed form {error:.2e}")
    print(f"load average {os.getloadavg()}")


if __name__ == "__main__":
    main()
