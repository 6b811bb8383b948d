"""Speed of the twin, measured as ratios within one run (absolute microseconds vary on shared VMs).

    python benchmarks/bench_twin.py            # everything: step costs, one full C2 sweep, twin paper --quick
    python benchmarks/bench_twin.py --quick    # the step costs only
    python benchmarks/bench_twin.py --full-paper   # everything, and the full twin paper

Prints, per simulated step (1 ms):

* a bare ``mj_step`` of the twin's model (the paper's 2-DOF, no rotor joint, the default), of the model with
  the prototype rotor on its hinge and the coupling equality (``TmdParameters.rotor_model = 'prototype'``),
  and bare ``mj_step1`` +
  ``mj_step2``;
* the closed-loop TwinPlant step on its Python loop (sensors, controller, damper, shaker amplifier, logging),
  passive and C2; a bare ``mj_step(nstep)`` call;
* a bare ``mujoco.batch`` step of 64 simulations on two threads, per simulation;
* the closed-loop batch engine (twin.engine.batch) per simulation and step, passive and C2, 64 slots all busy
  (every slot holds one point from rest for 20 s: the engine's cost without the tail of a sweep, where
  fewer slots are left);

their ratios to the bare ``mj_step``; then the wall time of one full C2 sweep (2.6-3.8 Hz at 0.005 Hz,
damping gain 0.7, F0 = 2 N, the zero-crossing estimator, ``twin frf`` defaults; with its batch steps and the
mean number of busy slots), of the passive sweep and
of ``twin paper --quick`` (and of the full ``twin paper``), and the bare ``mj_step`` again.

With the real MR damper (its chain: sensors, force tracking, MR damper): the TwinPlant step and the batch
engine's step with one slot and with 64 (n = 1 against the bare ``mj_step``); with ``--real-damper`` also the
wall time of ``twin frf --damper mr --controller C2 --damping-gain 0.7`` (default grid) and of
``twin experiment --quick``; with ``--full-experiment`` also the full ``twin experiment`` (every point's
steadiness reported). The step costs end with the compiled block (twin.engine.compiled: one ``mj_step(nstep)`` per run with the
control chain as MuJoCo's C control callback) against the loop and the bare steps, passive, C2 and the real
damper's C2, without and with the fail-safe supervisor and a stuck LVDT, in interleaved rounds on fresh plants (each round times every case once; the least is kept), so
that a shared machine's drifting load falls on all alike. The load average of the machine is printed at the
start and the end: the CPU may be shared.
"""

from __future__ import annotations

import argparse
import os
import tempfile
import time
from dataclasses import replace
from pathlib import Path

os.environ.setdefault("MUJOCO_GL", "disable")

import mujoco  # noqa: E402
import numpy as np  # noqa: E402
from mujoco import batch as mujoco_batch  # noqa: E402

from twin.engine.batch import run_batch  # noqa: E402
from twin.engine.stepped_sine import SteadyStateCriterion  # noqa: E402
from twin.engine.jobs import FrfJob, available_workers, run_frf
from twin.engine.factory import make_plant
from twin.engine.compiled import compile_time
from twin.plant.parameters import TmdParameters  # noqa: E402


def best_of(function, repeats: int = 5) -> float:
    """Returns the least wall time of ``repeats`` calls [s]."""
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        function()
        times.append(time.perf_counter() - start)
    return min(times)


def load() -> str:
    one, five, fifteen = os.getloadavg()
    return f"load average {one:.2f} {five:.2f} {fifteen:.2f} on {os.cpu_count()} cores"


def batch_closed_loop(job: FrfJob, slots: int = 64, dwell: float = 20.0) -> float:
    """Returns the wall time per simulation and step [us] of the batch engine: `slots` points from rest,
    each held for the same `dwell` (a criterion that is never met), so all slots stay busy to the end."""
    frequencies = 2.9 + 0.005 * np.arange(slots)
    fixed = SteadyStateCriterion(tolerance=1e-300, min_dwell=dwell, max_dwell=dwell + 0.5, stationary_blocks=0)
    top = frequencies[-1] if slots > 1 else frequencies[0] + 0.001  # one slot: a grid of one point
    segment = FrfJob(**{**job.__dict__, "fmin": frequencies[0], "fmax": top, "df": 0.005,
                        "refined_peaks": 0, "criterion": fixed})
    start, cpu = time.perf_counter(), time.process_time()
    result, = run_batch([segment], slots=slots, segments=slots, nthread=2, progress=False)
    wall, cpu = time.perf_counter() - start, time.process_time() - cpu
    steps = sum(round(p.dwell_s / segment.settings.timestep) for p in result.points)
    print(f"  ({job.controller}: {cpu / steps * 1e6:.2f} us CPU per sim-step, both threads)")
    return wall / steps * 1e6


def real_damper_timings(full: bool) -> None:
    """Times twin frf --damper mr (C2, 0.7, default grid), twin experiment --quick and, with ``full``, the
    full twin experiment, as the command line runs them."""
    from twin.studies.experiment import ExperimentRun, run_experiment
    from twin.studies.frf import write_frf

    workers = available_workers()
    with tempfile.TemporaryDirectory() as folder:
        job = FrfJob(controller="C2", damping_gain=0.7, damper="mr", workers=workers)
        start = time.perf_counter()
        summary = write_frf(job, Path(folder) / "frf")
        print(f"twin frf --damper mr --controller C2 --damping-gain 0.7: {time.perf_counter() - start:.1f} s wall, "
              f"{summary['grid_points']} points, {summary['steady_points']} steady, {summary['simulated_time_s']:.0f} s "
              f"simulated")
        for quick in (True, False) if full else (True,):
            start, cpu = time.perf_counter(), time.process_time()
            summary = run_experiment(Path(folder) / f"experiment{quick}", ExperimentRun(quick=quick, workers=workers),
                                     verbose=False)
            curves = summary["curves"].values()
            print(f"twin experiment{' --quick' if quick else ''}: {time.perf_counter() - start:.1f} s wall, "
                  f"{time.process_time() - cpu:.1f} s CPU of the main process; "
                  f"{sum(c['steady_points'] for c in curves)} of {sum(c['points'] for c in curves)} curve points "
                  f"steady; {sum(c['holds'] for c in summary['claims'])} of {len(summary['claims'])} claims hold")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--quick", action="store_true", help="step costs only (no sweep, no twin paper)")
    parser.add_argument("--steps", type=int, default=20_000, help="steps per timing (default 20000)")
    parser.add_argument("--full-paper", action="store_true", help="also time the full twin paper (several minutes)")
    parser.add_argument("--real-damper", action="store_true",
                        help="also time twin frf --damper mr (C2, 0.7) and twin experiment --quick")
    parser.add_argument("--full-experiment", action="store_true", help="also time the full twin experiment")
    args = parser.parse_args()
    print(load())
    n = args.steps
    passive_job = FrfJob(controller="passive")
    c2_job = FrfJob(controller="C2", damping_gain=0.7, residual_force=2.0)
    plant = make_plant(passive_job)
    plant.compiled_path = False  # the Python loop (the compiled block has its own lines)
    h = plant.model.opt.timestep
    model, data = plant.model, plant.data

    def bare_steps():
        for _ in range(n):
            mujoco.mj_step(model, data)

    def split_steps():
        for _ in range(n):
            mujoco.mj_step1(model, data)
            mujoco.mj_step2(model, data)

    hinge_plant = make_plant(replace(passive_job, tmd=TmdParameters(rotor_model="prototype")))
    hinge_model, hinge_data = hinge_plant.model, hinge_plant.data

    def hinge_steps():
        for _ in range(n):
            mujoco.mj_step(hinge_model, hinge_data)

    plant.run(3.0, 230.0, 1.0)  # warm up
    hinge_plant.run(3.0, 230.0, 1.0)
    hinge = best_of(hinge_steps) / n * 1e6
    twin = best_of(lambda: plant.run(3.0, 230.0, n * h)) / n * 1e6
    bare = best_of(bare_steps) / n * 1e6
    split = best_of(split_steps) / n * 1e6
    semi_active = make_plant(c2_job)
    semi_active.compiled_path = False
    semi_active.run(3.0, 230.0, 1.0)
    c2_step = best_of(lambda: semi_active.run(3.0, 230.0, n * h)) / n * 1e6
    sims = 64
    b = mujoco_batch.Batch(model, nsim=sims, nthread=2, persistent=True)
    b.reset()
    batch_steps = max(1, n // 16)
    bare_batch = best_of(lambda: [b.step(stage=mujoco.mjtStage.mjSTAGE_VEL) for _ in range(batch_steps)]) \
        / (batch_steps * sims) * 1e6
    bare_nstep = best_of(lambda: mujoco.mj_step(model, data, nstep=n)) / n * 1e6
    mr_job = FrfJob(controller="C2", damping_gain=0.7, residual_force=2.0, damper="mr")
    real = make_plant(mr_job)
    real.plant.compiled_path = False
    real.run(3.0, 230.0, 1.0)
    mr_step = best_of(lambda: real.run(3.0, 230.0, n * h)) / n * 1e6
    print("(CPU time of the process counts both threads; wall = CPU / 2 only on two otherwise idle cores)")
    batch_passive = batch_closed_loop(passive_job)
    batch_c2 = batch_closed_loop(c2_job)
    batch_mr = batch_closed_loop(mr_job)
    batch_closed_loop(mr_job, slots=1, dwell=2.0)  # compiled and warm
    batch_mr_single = batch_closed_loop(mr_job, slots=1)
    rows = [("bare mj_step", bare), ("bare mj_step, prototype rotor on its hinge", hinge),
            ("bare mj_step1 + mj_step2", split), ("bare mj_step(nstep), one call", bare_nstep),
            ("TwinPlant closed-loop step, passive", twin), ("TwinPlant closed-loop step, C2", c2_step),
            ("TwinPlant closed-loop step, real damper C2 (sensors, tracking)", mr_step),
            ("bare mujoco.batch step, 64 sims, 2 threads, per sim", bare_batch),
            ("batch engine closed loop, passive, 64 slots, per sim", batch_passive),
            ("batch engine closed loop, C2, 64 slots, per sim", batch_c2),
            ("batch engine closed loop, real damper C2, 64 slots, per sim", batch_mr),
            ("batch engine closed loop, real damper C2, 1 slot (n = 1)", batch_mr_single)]
    for name, value in rows:
        print(f"{name:55s} {value:7.2f} us  {value / bare:5.2f} x bare mj_step")
    # The compiled block against the loop and the bare step, interleaved (each round times every case once, the
    # least of the rounds is kept), so that a shared machine's drifting load falls on all of them alike.
    # the real damper's C2 with the fail-safe supervisor and a permanent stuck LVDT (it trips at once and stays in
    # its fallback: the supervisor's and the faults' per-tick work without its rare Python events)
    guarded_job = replace(mr_job, faults=("lvdt_stuck",), supervisor=True)
    jobs = {"passive": passive_job, "C2": c2_job, "real damper C2": mr_job, "+ supervisor, fault": guarded_job}
    loops, fasts = {name: make_plant(job) for name, job in jobs.items()}, {name: make_plant(job) for name, job in jobs.items()}
    for name, job in jobs.items():
        (loops[name].plant if job.damper == "mr" else loops[name]).compiled_path = False
        loops[name].run(3.0, 230.0, 1.0)
        fasts[name].run(3.0, 230.0, 1.0)
    rest = mujoco.MjData(model)  # bare steps of their own (the plants' states stay theirs)
    cases = {"bare mj_step": lambda: [mujoco.mj_step(model, rest) for _ in range(n)],
             "bare mj_step(nstep)": lambda: mujoco.mj_step(model, rest, nstep=n)}
    for name, loop in loops.items():
        cases[f"{name}, loop"] = lambda p=loop: p.run(3.0, 230.0, n * h)
        cases[f"{name}, compiled"] = lambda p=fasts[name]: p.run(3.0, 230.0, n * h)
    least = dict.fromkeys(cases, float("inf"))
    for _ in range(5):
        for name, case in cases.items():
            start = time.perf_counter()
            case()
            least[name] = min(least[name], (time.perf_counter() - start) / n * 1e6)
    print(f"interleaved, per step: bare mj_step {least['bare mj_step']:.2f} us, one mj_step(nstep) call "
          f"{least['bare mj_step(nstep)']:.2f} us; the compiled block's callback loaded in {compile_time() * 1e3:.0f} ms")
    for name in loops:
        loop, fast = least[f"{name}, loop"], least[f"{name}, compiled"]
        print(f"  {name:20s} loop {loop:6.2f} us {loop / least['bare mj_step']:5.2f} x, compiled block {fast:6.2f} us "
              f"{fast / least['bare mj_step']:5.2f} x bare mj_step ({fast / least['bare mj_step(nstep)']:.2f} x "
              f"mj_step(nstep))")
    print(f"batch engine overhead over the bare batch step: passive {batch_passive / bare_batch:.2f} x, "
          f"C2 {batch_c2 / bare_batch:.2f} x, real damper C2 {batch_mr / bare_batch:.2f} x")
    if args.real_damper or args.full_experiment:
        real_damper_timings(args.full_experiment)
    if not args.quick:
        job = FrfJob(controller="C2", damping_gain=0.7, residual_force=2.0, workers=available_workers())
        statistics = {}
        start, cpu = time.perf_counter(), time.process_time()
        result, = run_batch([job], nthread=job.workers, progress=False, statistics=statistics)  # as run_frf's
        wall, cpu = time.perf_counter() - start, time.process_time() - cpu
        simulated = float(np.sum(result.column("dwell_s")) + sum(p.dwell_s for p in result.peaks))
        steady = sum(p.steady for p in result.points)
        ticks = statistics["ticks"]
        print(f"full C2 sweep (twin frf --controller C2 --damping-gain 0.7 --residual-force 2, {len(result.points)} "
              f"points, {steady} steady, {job.workers} threads): {wall:.1f} s wall, {cpu:.1f} s CPU, {simulated:.0f} s "
              f"in the grid and the refined maxima ({statistics['slot_steps'] * job.settings.timestep:.0f} s with "
              f"every refinement point), {ticks} batch steps ({statistics['slot_steps'] / ticks:.1f} of "
              f"{statistics['slots']} slots busy on average); maximum {result.maximum.amplitude_ratio:.4f} at "
              f"{result.maximum.frequency_hz:.4f} Hz")
        job = FrfJob(controller="passive", workers=available_workers())
        start = time.perf_counter()
        result = run_frf(job, progress=False)
        print(f"full passive sweep (twin frf): {time.perf_counter() - start:.1f} s wall, "
              f"{float(np.sum(result.column('dwell_s'))):.0f} s simulated")
        from twin.studies.paper import PaperRun, run_paper

        with tempfile.TemporaryDirectory() as folder:
            start, cpu = time.perf_counter(), time.process_time()
            run_paper(Path(folder) / "paper", PaperRun(quick=True, workers=available_workers(), progress=False),
                      verbose=False)
            print(f"twin paper --quick: {time.perf_counter() - start:.1f} s wall, {time.process_time() - cpu:.1f} s CPU")
            if args.full_paper:
                start, cpu = time.perf_counter(), time.process_time()
                run_paper(Path(folder) / "full", PaperRun(workers=available_workers(), progress=False), verbose=False)
                print(f"twin paper: {time.perf_counter() - start:.1f} s wall, {time.process_time() - cpu:.1f} s CPU")
        print(f"bare mj_step again: {best_of(bare_steps) / n * 1e6:.2f} us (the VM's speed drifts; compare)")
    print(load())


if __name__ == "__main__":
    main()
