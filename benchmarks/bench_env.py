"""The environments' baselines and speed: what a learned controller has to beat, and what a step costs.

    python benchmarks/bench_env.py [--episodes N] [--skip-returns] [--skip-speed]

1. Per task of ``twin.env.load`` (30 s episodes, 210 s for wolgograd, ``control_decimation = 10``): the mean
   episode return of the passive TMD, the paper's C2 law (damping gain 0.7) and a uniformly random action
   (``twin.env.policies``), over N episodes (seeds 0 .. N-1; default 2), and the mean reward per step
   (minus the mean squared amplitude ratio of eq. (27) over the episode, start-up included).
2. Speed, microseconds per physics step (best of 5 after a warm-up): the engine's own loop (one
   ``TwinPlant.run`` of 6 s on the same model), ``load('harmonic')`` at ``control_decimation`` 1, 10 and 100,
   and the hand-written ``make()`` at the same decimations; the ratio to the engine's loop is the overhead.
   Then the cost of one short ``TwinPlant.run`` call and its fixed part (what every env step pays).

Ratios within one run are what count: the machine may be shared (its load is printed).
"""

from __future__ import annotations

import argparse
import os
import time

os.environ.setdefault("MUJOCO_GL", "disable")

import numpy as np  # noqa: E402

from controllers import NoControl  # noqa: E402
from twin.dampers import IdealDamper  # noqa: E402
from twin.env import TASKS, load, make, policies  # noqa: E402
from twin.parameters import BRIDGE_PRESETS, ShakerParameters, SimulationSettings, TmdParameters  # noqa: E402
from twin.simulation import TwinPlant  # noqa: E402

POLICIES = ("passive", "c2", "random")


def episode_return(env, policy) -> tuple[float, int]:
    """Returns (the episode's return, its steps)."""
    step, total, steps = env.reset(), 0.0, 0
    while not step.last():
        step = env.step(policy(step))
        total += step.reward
        steps += 1
    return total, steps


def returns(episodes: int) -> None:
    print(f"Mean episode return over {episodes} episodes (seeds 0..{episodes - 1}), control_decimation = 10; "
          "in brackets the mean reward per step")
    print(f"{'task':<12} " + " ".join(f"{name:>22}" for name in POLICIES) + "   seconds")
    for task in TASKS:
        start = time.perf_counter()
        cells = []
        for name in POLICIES:
            totals, steps = [], 0
            for seed in range(episodes):
                env = load(task, seed=seed, control_decimation=10)
                policy = (policies.random(env, seed=seed) if name == "random" else getattr(policies, name)(env))
                total, steps = episode_return(env, policy)
                totals.append(total)
            mean = float(np.mean(totals))
            cells.append(f"{mean:>12.4g} ({mean / steps:>7.2f})")
        print(f"{task:<12} " + " ".join(f"{cell:>22}" for cell in cells) + f"   {time.perf_counter() - start:7.1f}",
              flush=True)


def per_step(env, duration: float, repeats: int = 5) -> float:
    """Returns the wall time per physics step [us] of an episode of ``duration`` seconds (best of repeats)."""
    action = np.zeros(1)
    best = float("inf")
    for _ in range(repeats + 1):  # the first is a warm-up
        step = env.reset()
        start = time.perf_counter()
        while not step.last():
            step = env.step(action)
        best = min(best, time.perf_counter() - start)
    return best / round(duration / 1e-3) * 1e6


def speed() -> None:
    plant = TwinPlant(BRIDGE_PRESETS["nominal"], TmdParameters(), ShakerParameters(), SimulationSettings(),
                      NoControl(), IdealDamper())
    times = []
    for _ in range(6):
        plant.reset()
        start = time.perf_counter()
        plant.run(3.0, 230.0, 6.0)
        times.append(time.perf_counter() - start)
    own = min(times[1:]) / 6000 * 1e6
    print(f"\nSpeed [us per physics step], load average {os.getloadavg()[0]:.1f} on {os.cpu_count()} cores")
    print(f"engine's own loop (TwinPlant.run, 6 s in one call):  {own:7.1f}   1.00x")
    for decimation in (1, 10, 100):
        duration = 2.0 if decimation == 1 else 6.0
        cost = per_step(load("harmonic", frequency_hz=3.0, episode_duration=duration, control_decimation=decimation),
                        duration)
        print(f"load('harmonic'), control_decimation = {decimation:3d}:       {cost:7.1f}   {cost / own:4.2f}x")
        cost = per_step(make(frequency_hz=3.0, episode_duration=duration, control_decimation=decimation), duration)
        print(f"make(),           control_decimation = {decimation:3d}:       {cost:7.1f}   {cost / own:4.2f}x")
    plant.reset()
    for steps in (1, 10):
        calls = []
        for _ in range(5):
            start = time.perf_counter()
            for _ in range(200):
                plant.run(3.0, 230.0, steps * 1e-3)
            calls.append((time.perf_counter() - start) / 200 * 1e6)
        print(f"one {steps:2d}-step TwinPlant.run call: {min(calls):7.1f} us, of which fixed (less {steps} x the "
              f"own loop's step): {min(calls) - steps * own:7.1f} us")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--episodes", type=int, default=2)
    parser.add_argument("--skip-returns", action="store_true")
    parser.add_argument("--skip-speed", action="store_true")
    args = parser.parse_args()
    if not args.skip_speed:
        speed()
    if not args.skip_returns:
        print()
        returns(args.episodes)


if __name__ == "__main__":
    main()
