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

import mujoco  # noqa: E402
import numpy as np  # noqa: E402

from controllers import NoControl  # noqa: E402
from twin.plant.dampers import IdealDamper  # noqa: E402
from twin.env import TASKS, load, make, policies  # noqa: E402
from twin.plant.parameters import BRIDGE_PRESETS, ShakerParameters, SimulationSettings, TmdParameters  # noqa: E402
from twin.engine.simulation import TwinPlant  # noqa: E402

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


def _steps_seconds(env, steps: int) -> float:
    """Seconds for ``steps`` env steps under a constant action (0 N), from a reset (not timed)."""
    action = np.zeros(1)
    env.reset()
    step = env.step
    start = time.perf_counter()
    for _ in range(steps):
        step(action)
    return time.perf_counter() - start


def _bare_seconds(model, decimation: int, steps: int) -> float:
    """Seconds for ``steps`` times ``decimation`` bare ``mujoco.mj_step`` calls on ``model`` (its own MjData)."""
    data = mujoco.MjData(model)
    mj_step = mujoco.mj_step
    start = time.perf_counter()
    for _ in range(steps):
        for _ in range(decimation):
            mj_step(model, data)
    return time.perf_counter() - start


def environment_step(rounds: int = 15, duration: float = 1.0) -> None:
    """The environment step against the bare ``mj_step`` calls it makes, on the task's own model, in one run:
    ``load('harmonic')`` (the compiled step, and the former step on TwinPlant.run: ``physics.compiled_step =
    False``) and ``make()``, each at control_decimation 10 and 1, a constant action, microseconds per env step
    (best of the interleaved rounds of ``duration`` simulated seconds)."""
    configurations, bare = {}, {}
    for decimation in (10, 1):
        steps = round(duration / (decimation * 1e-3))
        for name, factory, compiled_step in (("load('harmonic'), compiled step", partial(load, "harmonic"), True),
                                             ("load('harmonic'), on TwinPlant.run", partial(load, "harmonic"), False),
                                             ("make(), compiled step", make, True)):
            env = factory(frequency_hz=3.0, episode_duration=1000.0, control_decimation=decimation)
            (env.physics if hasattr(env, "physics") else env).compiled_step = compiled_step
            configurations[name, decimation] = partial(_steps_seconds, env, steps)
        model = env.plant.model
        bare[decimation] = partial(_bare_seconds, model, decimation, steps)
    best = dict.fromkeys(list(configurations) + [("bare", d) for d in bare], float("inf"))
    for _ in range(rounds + 1):  # the first round is a warm-up
        for (name, decimation), run in configurations.items():
            best[name, decimation] = min(best[name, decimation], run())
            best["bare", decimation] = min(best["bare", decimation], bare[decimation]())
    print(f"The environment step against its bare mj_step calls [us per env step], best of {rounds} interleaved "
          f"rounds of {duration:g} s; load average {os.getloadavg()[0]:.1f} on {os.cpu_count()} cores")
    for decimation in bare:
        steps = round(duration / (decimation * 1e-3))
        reference = best["bare", decimation]
        print(f"control_decimation = {decimation}: {decimation} bare mj_step calls {reference / steps * 1e6:7.1f} us")
        for (name, d), seconds in best.items():
            if d == decimation and name != "bare":
                print(f"  {name:<38} {seconds / steps * 1e6:7.1f} us   {seconds / reference:5.2f}x")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--episodes", type=int, default=2)
    parser.add_argument("--skip-returns", action="store_true")
    parser.add_argument("--skip-speed", action="store_true")
    args = parser.parse_args()
    if not args.skip_speed:
        environment_step()
        print()
        speed()
    if not args.skip_returns:
        print()
        returns(args.episodes)


if __name__ == "__main__":
    main()
