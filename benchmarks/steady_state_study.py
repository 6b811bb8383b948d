"""Does the stationary-modulation verdict of twin.engine.stepped_sine report the amplitude of a long dwell?

For semi-active points whose amplitude never settles to a fixed value (C1/C2 at damping gain 0.7,
F0 = 2 N, between about 2.85 and 3.0 Hz), this script reaches each frequency by a warm-started sweep (as
in an FRF), saves the state, and then

* runs ``twin.engine.stepped_sine.steady_state_point`` with the default semi-active criterion (what the FRF reports);
* from the same state, holds the frequency for 300 s and takes sqrt(2) rms of x1 over the last 250 s
  (whole excitation periods; some fifty modulation periods): the reference;
* reports the old criterion's number beside them: the last 5 s at the 60-s cap, flagged unsteady.

    PYTHONPATH=$PWD python benchmarks/steady_state_study.py            # C2 2.85 .. 3.00 Hz
    PYTHONPATH=$PWD python benchmarks/steady_state_study.py --law C1 --frequencies 2.9 2.95
"""

from __future__ import annotations

import argparse
import math
import os
import time
from dataclasses import replace

os.environ.setdefault("MUJOCO_GL", "disable")

import numpy as np  # noqa: E402

from twin.engine.stepped_sine import SteadyStateCriterion, block_duration, steady_state_point  # noqa: E402
from twin.engine.jobs import FrfJob
from twin.engine.factory import make_plant


def long_dwell(plant, frequency, force_amplitude, duration=300.0, tail=250.0):
    """Returns (amplitude over the last `tail` s, block amplitudes [m]) of a `duration`-s hold."""
    block = block_duration(frequency, SteadyStateCriterion())
    blocks = int(math.ceil(duration / block))
    squares = []
    for _ in range(blocks):
        rec = plant.run(frequency, force_amplitude, block)
        squares.append(float(np.mean(rec.deck_displacement ** 2)))
    keep = int(round(tail / block))
    squares = np.array(squares)
    return math.sqrt(2 * squares[-keep:].mean()), np.sqrt(2 * squares)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--law", default="C2")
    parser.add_argument("--frequencies", type=float, nargs="+", default=[2.85, 2.9, 2.95, 3.0])
    parser.add_argument("--df", type=float, default=0.05, help="warm-start sweep step [Hz]")
    parser.add_argument("--frequency-source", default="known", help="known (twin paper's) or zero_crossings")
    parser.add_argument("--stationary-blocks", type=int, default=None, help="override the criterion's")
    parser.add_argument("--stationary-tolerance", type=float, default=None, help="override the criterion's")
    args = parser.parse_args()
    job = FrfJob(controller=args.law, damping_gain=0.7, residual_force=2.0, frequency_source=args.frequency_source)
    overrides = {name: value for name, value in (("stationary_blocks", args.stationary_blocks),
                                                 ("stationary_tolerance", args.stationary_tolerance)) if value is not None}
    job = replace(job, criterion=replace(job.criterion, **overrides))
    old = SteadyStateCriterion(max_dwell=60.0, stationary_blocks=0)
    print(f"{args.law}, damping gain 0.7, F0 = 2 N, Fw = {job.force_amplitude:g} N, frequency {args.frequency_source}; "
          f"criterion {job.criterion}; amplitudes of x1 [mm]")
    print(f"{'f Hz':>6s} {'300-s ref':>9s} {'new':>9s} {'err':>8s} {'dwell':>6s} {'steady':>6s} {'window':>6s} "
          f"{'modul.':>7s} {'old 60 s':>9s} {'err':>8s}  envelope over 300 s")
    start = time.perf_counter()
    for f in args.frequencies:
        plant = make_plant(job)
        plant.reset()
        for g in np.arange(f - 0.1, f - 1e-9, args.df):
            steady_state_point(plant, g, job.force_amplitude, job.criterion, 1.0)
        saved = plant.snapshot()
        new, _ = steady_state_point(plant, f, job.force_amplitude, job.criterion, 1.0)
        plant.restore(saved)
        previous, _ = steady_state_point(plant, f, job.force_amplitude, old, 1.0)
        plant.restore(saved)
        reference, envelope = long_dwell(plant, f, job.force_amplitude)
        tail = envelope[-250:]
        print(f"{f:6.3f} {1e3 * reference:9.4f} {1e3 * new.deck_amplitude_m:9.4f} "
              f"{new.deck_amplitude_m / reference - 1:+8.2e} {new.dwell_s:6.1f} {str(new.steady):>6s} "
              f"{new.evaluation_window_s:6.1f} {new.amplitude_modulation:7.4f} {1e3 * previous.deck_amplitude_m:9.4f} "
              f"{previous.deck_amplitude_m / reference - 1:+8.2e}  "
              f"{(tail.max() - tail.min()) / tail.mean():.4f} (max-min)/mean of 1-s blocks")
    print(f"wall {time.perf_counter() - start:.0f} s")


if __name__ == "__main__":
    main()
