"""Speed of the twin, measured as ratios within one run (absolute microseconds vary on shared VMs).

    python benchmarks/bench_twin.py            # everything, including the default FRF sweep
    python benchmarks/bench_twin.py --quick    # without the sweep

Prints microseconds per closed-loop twin step (sensors, controller, damper, shaker amplifier,
mj_step1/mj_step2, logging), per bare mj_step of the same model, per bare mj_step1 + mj_step2, their
ratios, and the wall time of the default ``twin frf`` sweep.
"""

from __future__ import annotations

import argparse
import os
import time

os.environ.setdefault("MUJOCO_GL", "disable")

import mujoco  # noqa: E402
import numpy as np  # noqa: E402

from controllers import PassiveViscous  # noqa: E402
from twin.dampers import IdealDamper  # noqa: E402
from twin.jobs import FrfJob, available_workers, make_plant, run_frf  # noqa: E402
from twin.parameters import BRIDGE_PRESETS, ShakerParameters, SimulationSettings, TmdParameters, den_hartog_damping  # noqa: E402
from twin.simulation import TwinPlant  # noqa: E402


def best_of(function, repeats: int = 7) -> float:
    """Returns the least wall time of ``repeats`` calls [s]."""
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        function()
        times.append(time.perf_counter() - start)
    return min(times)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--quick", action="store_true", help="skip the FRF sweep")
    parser.add_argument("--steps", type=int, default=20_000, help="steps per timing (default 20000)")
    args = parser.parse_args()
    n = args.steps
    tmd = TmdParameters()
    plant = TwinPlant(BRIDGE_PRESETS["nominal"], tmd, ShakerParameters(), SimulationSettings(),
                      PassiveViscous(den_hartog_damping(tmd)), IdealDamper())
    h = plant.model.opt.timestep
    model, data = plant.model, plant.data

    def twin_steps():
        plant.run(3.0, 100.0, n * h)

    def bare_steps():
        for _ in range(n):
            mujoco.mj_step(model, data)

    def split_steps():
        for _ in range(n):
            mujoco.mj_step1(model, data)
            mujoco.mj_step2(model, data)

    plant.run(3.0, 100.0, 1.0)  # warm up
    twin = best_of(twin_steps) / n * 1e6
    bare = best_of(bare_steps) / n * 1e6
    split = best_of(split_steps) / n * 1e6
    semi_active = make_plant(FrfJob(controller="C2", damping_gain=0.7, residual_force=2.0))
    semi_active.run(3.0, 230.0, 1.0)
    c2_step = best_of(lambda: semi_active.run(3.0, 230.0, n * h)) / n * 1e6
    print(f"closed-loop twin step      {twin:7.2f} us  (passive TMD)")
    print(f"closed-loop twin step      {c2_step:7.2f} us  (C2, zero-crossing estimator)")
    print(f"bare mj_step               {bare:7.2f} us")
    print(f"bare mj_step1 + mj_step2   {split:7.2f} us")
    print(f"ratio twin / bare mj_step  {twin / bare:7.2f}  (passive), {c2_step / bare:.2f} (C2)")
    print(f"ratio twin / step1+step2   {twin / split:7.2f}")
    if not args.quick:
        job = FrfJob(workers=available_workers())
        start = time.perf_counter()
        result = run_frf(job)
        wall = time.perf_counter() - start
        simulated = float(np.sum(result.column("dwell_s")))
        print(f"default FRF sweep (twin frf, {len(result.points)} points, {job.workers} workers): {wall:.1f} s wall, "
              f"{simulated:.0f} s simulated, {simulated / wall:.0f}x real time")


if __name__ == "__main__":
    main()
