"""Speed of the dm_env environment against the twin's own loop (ratios within one run are what count).

    python benchmarks/bench_env.py

Prints microseconds per control tick for: the plant's own loop (one ``TwinPlant.run`` of 6 s, best of 7), the
environment at 1, 10 and 100 ticks per step, and one 1-tick ``TwinPlant.run`` call (its fixed cost).
"""

from __future__ import annotations

import os
import time
import timeit

os.environ.setdefault("MUJOCO_GL", "disable")

import numpy as np  # noqa: E402

from controllers import NoControl  # noqa: E402
from twin.plant.dampers import IdealDamper  # noqa: E402
from twin.env import make  # noqa: E402
from twin.plant.parameters import BRIDGE_PRESETS, ShakerParameters, SimulationSettings, TmdParameters  # noqa: E402
from twin.engine.simulation import TwinPlant  # noqa: E402


def per_tick_of_env(decimation: int, ticks: int = 6000) -> float:
    """Returns the wall time per control tick [us] of an episode of ``ticks`` ticks (best of 5)."""
    env = make(frequency_hz=3.0, episode_duration=ticks * 1e-3, control_decimation=decimation)
    action = np.zeros(1)
    best = float("inf")
    for _ in range(5):
        step = env.reset()
        start = time.perf_counter()
        while not step.last():
            step = env.step(action)
        best = min(best, time.perf_counter() - start)
    return best / ticks * 1e6


def main() -> None:
    plant = TwinPlant(BRIDGE_PRESETS["nominal"], TmdParameters(), ShakerParameters(), SimulationSettings(),
                      NoControl(), IdealDamper())
    own = min(timeit.repeat(lambda: (plant.reset(), plant.run(3.0, 230.0, 6.0)), number=1, repeat=7)) / 6000 * 1e6
    plant.reset()
    one_call = min(timeit.repeat(lambda: plant.run(3.0, 230.0, 1e-3), number=500, repeat=3)) / 500 * 1e6
    print(f"twin's own loop (6 s in one run call):    {own:8.1f} us/tick   1.0x")
    for decimation in (1, 10, 100):
        cost = per_tick_of_env(decimation)
        print(f"env, control_decimation = {decimation:3d}:           {cost:8.1f} us/tick  {cost / own:5.1f}x")
    print(f"one 1-tick TwinPlant.run call:             {one_call:8.1f} us")


if __name__ == "__main__":
    main()
