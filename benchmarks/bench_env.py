"""The environments' baselines and speed: what a learned controller has to beat, and what a step costs.

    python benchmarks/bench_env.py [--episodes N] [--skip-returns] [--skip-speed]

1. Per task of ``twin.env.load`` (30 s episodes, 210 s for wolgograd, ``control_decimation = 10``): the mean
   episode return of the passive TMD, the paper's C2 law (damping gain 0.7) and a uniformly random action
   (``twin.env.policies``), over N episodes (seeds 0 .. N-1; default 2), and the mean reward per step
   (minus the mean squared amplitude ratio of eq. (27) over the episode, start-up included).
2. Speed, microseconds per physics step (best of 15 interleaved rounds of 1 s of simulated time): the
   engine's own loop (one ``TwinPlant.run`` call on the same model), ``load('harmonic')`` at
   ``control_decimation`` 1, 10 and 100, the hand-written ``make()`` at the same decimations, and
   ``TwinPlant.run`` called every 1 or 10 steps (its fixed cost per call, which every env step pays);
   the ratio to the engine's loop is the overhead.

Ratios within one run are what count: the machine may be shared (its load is printed).
"""

from __future__ import annotations

import argparse
import os
import time
from functools import partial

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


def _episode_seconds(env) -> float:
    action = np.zeros(1)
    step = env.reset()
    start = time.perf_counter()
    while not step.last():
        step = env.step(action)
    return time.perf_counter() - start


def speed(rounds: int = 15, duration: float = 1.0) -> None:
    """Microseconds per physics step, each configuration timed once per round, interleaved (the machine is
    shared: a burst of another process's load hits every configuration alike), the best round kept."""
    plant = TwinPlant(BRIDGE_PRESETS["nominal"], TmdParameters(), ShakerParameters(), SimulationSettings(),
                      NoControl(), IdealDamper())
    steps = round(duration / 1e-3)

    def own():
        plant.reset()
        start = time.perf_counter()
        plant.run(3.0, 230.0, duration)
        return time.perf_counter() - start

    def calls(n):
        def timed():
            start = time.perf_counter()
            for _ in range(steps // n):
                plant.run(3.0, 230.0, n * 1e-3)
            return time.perf_counter() - start
        return timed

    configurations = {"engine's own loop (TwinPlant.run, one call)": own}
    for decimation in (1, 10, 100):
        for name, factory in (("load('harmonic')", partial(load, "harmonic")), ("make()", make)):
            env = factory(frequency_hz=3.0, episode_duration=duration, control_decimation=decimation)
            configurations[f"{name + ',':<17} control_decimation = {decimation:3d}"] = (
                lambda env=env: _episode_seconds(env))
    for n in (1, 10):
        configurations[f"TwinPlant.run in calls of {n:2d} steps"] = calls(n)
    best = {name: float("inf") for name in configurations}
    for _ in range(rounds + 1):  # the first round is a warm-up
        for name, run in configurations.items():
            best[name] = min(best[name], run() / steps * 1e6)
    reference = best["engine's own loop (TwinPlant.run, one call)"]
    print(f"Speed [us per physics step], best of {rounds} interleaved rounds of {duration:g} s; load average "
          f"{os.getloadavg()[0]:.1f} on {os.cpu_count()} cores")
    for name, cost in best.items():
        print(f"{name:<46} {cost:7.1f}   {cost / reference:5.2f}x")
    for n in (1, 10):
        fixed = (best[f"TwinPlant.run in calls of {n:2d} steps"] - reference) * n
        print(f"fixed cost of one TwinPlant.run call ({n:2d} steps): {fixed:6.1f} us")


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
