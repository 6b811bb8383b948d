"""Batch engine of FRFs: many points of many curves of the MuJoCo twin stepped together on both cores.

``mujoco.batch.Batch`` steps ``nsim`` simulations of the twin's model on a C thread pool
(bit-identical to stepping each with ``mj_step``). Each simulation ("slot") runs one task at a time: with ``FrfJob.start = 'predicted'`` one grid
point from its predicted steady state (twin.plant.steady_start, as ``TwinPlant.start_in_steady_state``) or one
point of a refinement round (:func:`twin.engine.stepped_sine.refine_in_rounds`); with 'warm' a contiguous segment of one
stepped-sine curve (from rest, warm-started from point to point as in :func:`twin.engine.stepped_sine.stepped_sine`) or
the bounded search of one peak; or one steady state (:class:`BatchTask`). Each slot leaves a frequency when *its own* steady-state criterion is
met, so a slot's dwell and results do not depend on the other slots.

What a slot computes is, operation by operation, what :class:`twin.engine.simulation.TwinPlant` computes for
the same job (tests/test_batch.py checks the FRF points against TwinPlant's):

* the control tick sees the current state: the batch is persistent and every ``step(stage=mjSTAGE_VEL)``
  leaves the position and velocity stages computed at the new state, from which the next step
  continues; this is TwinPlant's ``mj_step1`` -> controller -> ``mj_step2`` split, with the same
  arithmetic (trajectories are bit-identical on this machine). The controller's x_d and xdot_d are read
  from ``qpos``/``qvel``, of which the model's ``jointpos``/``jointvel`` sensors that TwinPlant reads are
  exact copies; the batch's models skip the sensor stage (mjDSBL_SENSOR: it would compute the shaker's
  accelerometer, an ``mj_rnePostConstraint``, every step for nothing);
* the controllers are the scalar objects of :mod:`controllers`, run over all slots by
  :class:`controllers.vectorised.VectorisedController`; the ideal damper (7)-(8) and the shaker's
  amplifier are the compiled functions ``twin.plant.dampers.ideal_damper_force`` and :mod:`twin.plant.shaker` that
  ``IdealDamper`` and ``TwinPlant.run`` call;
* blocks, dwell, the steady-state verdict and the evaluation window are those of :mod:`twin.engine.stepped_sine`
  (``block_duration``, ``block_verdict``, ``window_point``); peaks are refined with the same bounded
  scipy search, its objective answered by the slot that holds the peak's task, or in the same rounds
  (twin.engine.stepped_sine.rounds: the 'predicted' curves, and the real damper's, each point from the
  state saved at the grid maximum, sensors, noise position and force tracking included).

The ideal damper and the real MR damper with its experimental chain (twin.studies.experiment: sensors with the
seed's noise, the force law on the measured x_d and xdot_d, force tracking, the MR damper; eq. (28) from the
measured laser and accelerometer) are supported, the slots running the control tick of twin.engine.tick (which the
compiled single run, twin.engine.compiled, runs at n = 1), with the devices' compiled per-slot kernels
(twin.plant.sensors.sensors_tick, controllers.force_tracking.tracking_tick, twin.plant.mr_damper.mr_damper_tick) that the
scalar devices on TwinPlant call, so a real-damper point is TwinPlant's to the bit (tests/test_batch_mr.py);
a control period equal to the physics step is required; everything else (the modal plant, other dampers,
sub-stepped control) runs on TwinPlant (:func:`supports`).
"""

from __future__ import annotations

import contextlib
import copy
import ctypes
import math
import mmap
import time
from collections import deque
from dataclasses import dataclass, field

import mujoco
from mujoco import batch as mujoco_batch
from mujoco.introspect import ast_nodes, structs
import numpy as np
from threadpoolctl import threadpool_limits

from controllers.supervisor import CAUSES as _SUPERVISOR_CAUSES
from controllers.supervisor import PARAMETER_COLUMNS as _SUPERVISOR_PARAMETERS
from controllers.supervisor import STATE_COLUMNS as _SUPERVISOR_STATE
from controllers import registry
from controllers.vectorised import VectorisedController
from twin.engine import tick as tick_module
from twin.engine.tick import (ACCELERATION_OFFSET, ACCELERATION_PART_OFFSET, BATCH_DATA, CHAIN_LOG, COLUMNS, CTRL_OFFSET,
                              DISCOVERED, DISCOVERING, FIELD_SLOT, PLANT_LOG, QPOS_OFFSET, QVEL_OFFSET, Chain, Law, Logs,
                              Plant, Safety, Shaker, Tables, TickRun, batch_callback, batch_table, column, control_callback,
                              fill_table, plant_index, set_device_values)
from twin.engine.stepped_sine import (FrfPoint, FrfResult, _amplitude, block_duration, block_verdict, bounded_search,
                                      interior_maxima, rounds, window_point)
from twin.plant.dampers import kernel_force_limit
from twin.plant.laws import design_context, gains_of, law_label
from twin.plant.model import build_model, set_steady_state
from twin.plant.mr_damper import STATE_COLUMNS as _DAMPER_STATE
from twin.plant.law_names import LOCKED
from twin.plant.parameters import (ParameterError, SimulationSettings, available_workers, require_one_mode,
                                   several_modes)
from twin.engine.processes import worker_pool
from twin.plant.faults import TABLE_COLUMNS as _FAULT_COLUMNS
from twin.plant.sensors import noise_block
from twin.plant.record import SimulationError, check_divergence, check_travel
from twin.engine.simulation import record_mujoco_warnings
from twin.engine.factory import job_faults, job_supervisor, make_controller
from tqdm import tqdm
from controllers import NoControl
from types import SimpleNamespace
from twin.engine.measured import measured_point, mr_devices

__all__ = ["supports", "run_batch", "BatchTask", "RecordTask", "DEFAULT_SLOTS", "WORTHWHILE_SLOTS", "default_segments"]

# Simulations stepped together. The per-sim-step cost with two threads falls from 4.6 us at 16 to 4.0 us
# at 64 and stays there (benchmarks/bench_twin.py).
DEFAULT_SLOTS = 64
_VEL = int(mujoco.mjtStage.mjSTAGE_VEL)
_NONE = int(mujoco.mjtStage.mjSTAGE_NONE)
_TWO_PI = 2 * math.pi
_LAST_FORCE = _DAMPER_STATE.index("last_force")
_TRIPS = _SUPERVISOR_STATE.index("trips")
_CAUSE = _SUPERVISOR_STATE.index("cause")
_FALLBACK_STATE = _SUPERVISOR_STATE.index("fallback")
# the columns of twin.engine.tick's groups that the engine sets
_START, _TICKS, _TIMESTEP, _LOG_ROW = (column(f"plant.clock.{name}") for name in ("start", "ticks", "timestep", "log_row"))
_REAL, _FRESH, _NOISE_ROW = (column(f"chain.flags.{name}") for name in ("real", "fresh", "noise_row"))
_RESIDUAL, _FORCE_LIMIT, _TORQUE_PER_FORCE, _HALF_OIL, _HELD_ACCELERATION = (
    column(f"chain.values.{name}") for name in ("residual_force", "force_limit", "torque_per_force", "half_oil_damping",
                                                "held_acceleration"))
_SUPERVISED, _FAULT_COUNT, _FAULT_BURSTS, _FAULT_NOISE_ROW = (
    column(f"safety.flags.{name}") for name in ("supervised", "fault_count", "fault_bursts", "fault_noise_row"))
_FAULT_RANGE = column("safety.values.fault_range")
(_PHASE, _PHASE_STEP, _HALF_PHASE_STEP, _FEED_FORWARD, _TARGET_POSITION, _TARGET_VELOCITY, _POSITION_GAIN,
 _VELOCITY_GAIN, _KNOWN_FREQUENCY) = (column(f"shaker.values.{name}") for name in COLUMNS["shaker.values"])
_RESET = object()
_PREDICTED = object()
# The predicted steady states are within 1-4 % of the twin's for C1-C3 (exact for the locked and passive
# cases): a speculative refinement waits until the known maximum exceeds every missing point's prediction by
# this much (docs/speed.md).
_PREDICTION_MARGIN = 0.05


#: The dampers a slot can run: the ideal damper (7)-(8) and the real MR damper with its experimental chain
#: (sensors -> force tracking -> MR damper, twin.studies.experiment).
DAMPERS = ("ideal", "mr")


def supports(job) -> bool:
    """Whether the batch engine can run this FrfJob (MuJoCo twin, the ideal or the real MR damper, control
    at every step, a force law :class:`VectorisedController` runs, a bridge of one mode: its rows read the deck as
    the one-mode model's)."""
    return (job.plant == "twin" and job.damper in DAMPERS and job.settings.substeps == 1
            and not several_modes(job.bridge_parameters) and VectorisedController.supports(make_controller(job)))


@dataclass
class _Dwell:
    """A task's request: hold ``frequency_hz`` until steady, starting from rest, a snapshot or (None)
    where the slot is."""

    frequency_hz: float
    start: object = None
    keep_window: bool = False
    prediction: object = None  # with start _PREDICTED: the SteadyStart (None: there is none, start from rest)
    force_amplitude: float | None = None  # Fw [N] of this dwell (None: the job's)
    fixed_steps: int | None = None  # a run of this many steps instead of a dwell until steady (RecordTask)


@dataclass
class _Outcome:
    point: FrfPoint
    snapshot: object
    window: dict | None


@dataclass
class BatchTask:
    """One steady state of a job at ``frequency_hz`` from rest, whose evaluation window is kept
    (``outcome.window`` holds time, deck_displacement, stroke, damper_force, disturbing_force)."""

    job: object
    frequency_hz: float
    outcome: _Outcome | None = None


@dataclass
class RecordTask:
    """Runs of fixed durations of a job, the first from rest, each continuing from the previous one with its
    own excitation frequency and amplitude (the shaker's phase goes on), as consecutive ``TwinPlant.run``
    calls: ``runs`` is a list of (frequency [Hz], Fw [N], duration [s], keep). ``outcome`` receives, per run
    with keep true, a dict of its record (time, deck_displacement, stroke, stroke_velocity, damper_force,
    disturbing_force, stop_force; with the real damper also desired_force, clipped_force, current_command, coil_current,
    measured_damper_force) and ``law``, a copy of the force law at the run's end; None for the others."""

    job: object
    runs: list
    outcome: list | None = None


def _record(task: RecordTask, timestep: float):
    outcomes = []
    for k, (frequency, amplitude, duration, keep) in enumerate(task.runs):
        outcome = yield _Dwell(float(frequency), _RESET if k == 0 else None, keep_window=bool(keep),
                               force_amplitude=float(amplitude), fixed_steps=int(round(duration / timestep)))
        outcomes.append(outcome.window)
    task.outcome = outcomes


@dataclass
class _Curve:
    job: object
    label: str
    frequencies: np.ndarray
    points: list = field(default_factory=list)
    snapshots: list = field(default_factory=list)
    peaks: list = field(default_factory=list)
    pending: int = 0
    refining: dict = field(default_factory=dict)       # 'predicted': grid index -> its refined peak (or None)
    expected_ratio: np.ndarray | None = None           # 'predicted': each point's predicted X1 k1 / Fw (inf: none)
    predictions: list = field(default_factory=list)    # 'predicted': each grid point's SteadyStart (or None)
    maxima: list | None = None                         # the refined maxima, once the grid is complete
    bar: object = None
    supervisor: dict = field(default_factory=dict)     # 'warm': grid index -> (trips, cause code) since its segment's start


def _segment(curve: _Curve, start: int, stop: int):
    """Task: points start..stop-1 of a curve, the first from rest."""
    for i in range(start, stop):
        outcome = yield _Dwell(curve.frequencies[i], _RESET if i == start else None)
        curve.points[i], curve.snapshots[i] = outcome.point, outcome.snapshot
        trips = _Chain.supervisor_trips_of(outcome.snapshot[3])  # the supervisor's since the segment's start
        if trips is not None:
            before = curve.supervisor[i - 1][0] if i > start else 0
            curve.supervisor[i] = (trips[0], trips[1], trips[0] - before)
        if curve.bar is not None:
            curve.bar.update(1)


def _point(curve: _Curve, index: int):
    """Task: one grid point from its predicted steady state."""
    outcome = yield _Dwell(curve.frequencies[index], _PREDICTED, prediction=curve.predictions[index])
    curve.points[index] = outcome.point
    if curve.bar is not None:
        curve.bar.update(1)


class _Rounds:
    """The refinement of one maximum in rounds (:func:`twin.engine.stepped_sine.rounds`, driven here): each
    round's points are queued as tasks of their own; the last of a round sends the round, ascending in
    frequency, and queues the next."""

    def __init__(self, curve: _Curve, index: int, tasks: deque, snapshot=None):
        self.curve, self.tasks, self.index, self.snapshot = curve, tasks, index, snapshot
        curve.refining[index] = None
        self.refinement = rounds(curve.frequencies[index - 1], curve.frequencies[index + 1], curve.points[index])
        self._queue_round(next(self.refinement))

    def _queue_round(self, frequencies):
        self.pending, self.results = len(frequencies), []
        for f in frequencies[::-1]:  # appendleft: the round's points first, in ascending order
            self.tasks.appendleft((self.curve.job, self._evaluate(float(f))))

    def _evaluate(self, frequency: float):
        # from the predicted steady state ('predicted'), or from the snapshot at the grid maximum (the real
        # damper's warm curves, as twin.engine.stepped_sine.refine_maximum in_rounds)
        outcome = yield (_Dwell(frequency, _PREDICTED, prediction=_prediction(self.curve.job, frequency))
                         if self.snapshot is None else _Dwell(frequency, self.snapshot))
        self.results.append(outcome.point)
        self.pending -= 1
        if self.pending == 0:
            try:
                self._queue_round(self.refinement.send(sorted(self.results, key=lambda p: p.frequency_hz)))
            except StopIteration as stop:
                self.curve.refining[self.index] = stop.value


def _refinement(curve: _Curve, index: int, tolerance: float = 2e-4):
    """Task: the bounded search (:func:`twin.engine.stepped_sine.bounded_search`) around grid point ``index``,
    every evaluation from its predicted steady state (else from the state saved at that point), each answered
    by this task's slot."""
    snapshot = curve.snapshots[index]
    search = bounded_search(curve.frequencies[index - 1], curve.frequencies[index + 1], tolerance)
    try:
        f = next(search)
        while True:
            # as twin.engine.stepped_sine.refine_maximum: from the predicted steady state where there is one,
            # else from the snapshot
            prediction = _prediction(curve.job, f)
            outcome = yield (_Dwell(f, _PREDICTED, prediction=prediction) if prediction is not None
                             else _Dwell(f, snapshot))
            f = search.send(outcome.point)
    except StopIteration as stop:
        curve.peaks.append(stop.value)
    finally:
        search.close()


def _prediction(job, frequency_hz: float):
    """Returns the predicted steady state of ``job`` at ``frequency_hz`` (as TwinPlant.start_in_steady_state),
    or None where there is none (the real damper's chain: MeasuredPlant.start_in_steady_state)."""
    if job.damper == "mr":
        return None
    from twin.plant.steady_start import predict_steady_state  # (the laws C1-C3 compile: not for an exact FRF)

    return predict_steady_state(job.bridge_parameters, job.device, make_controller(job), frequency_hz=frequency_hz,
                                force_amplitude=job.force_amplitude, residual_force=job.residual_force,
                                control_period=job.settings.control_period, locked=job.controller == LOCKED,
                                force_limit=job.force_limit)


# From this many predicted grid points on, they are computed in ``nthread`` processes before the batch starts
# (about 12 ms each for C1-C3: 2.4 s of a single C2 sweep, an estimated fifth of the full twin paper, on one core).
PARALLEL_PREDICTIONS = 100


def _prediction_request(request):
    return _prediction(*request)


def _grid_predictions(curves, nthread: int) -> list[list]:
    """Returns each curve's predicted steady states at its grid frequencies (:func:`_prediction`), computed in
    ``nthread`` processes when there are many (the same numbers: the same code on the same machine)."""
    requests = [(curve.job, float(f)) for curve in curves for f in curve.frequencies]
    if nthread > 1 and len(requests) >= PARALLEL_PREDICTIONS:
        with worker_pool(nthread) as pool:
            flat = list(pool.map(_prediction_request, requests, chunksize=max(1, len(requests) // (8 * nthread))))
    else:
        flat = [_prediction(*request) for request in requests]
    out, start = [], 0
    for curve in curves:
        out.append(flat[start:start + len(curve.frequencies)])
        start += len(curve.frequencies)
    return out


def _single(task: BatchTask):
    if task.job.start == "predicted":
        request = _Dwell(task.frequency_hz, _PREDICTED, keep_window=True,
                         prediction=_prediction(task.job, task.frequency_hz))
    else:
        request = _Dwell(task.frequency_hz, _RESET, keep_window=True)
    task.outcome = yield request


class _Engine:
    """The slots, their batch and the step loop (one SimulationSettings for all jobs)."""

    def __init__(self, settings, slots: int, nthread: int):
        self.settings = settings
        self.slots = slots
        self.nthread = nthread
        self._built = {}
        self.batch = None
        self.record_steps = 0  # the longest record of a RecordTask (the ring holds it)
        self.curve_jobs = ()  # the FrfJobs of the curves (run's ``failures`` drops only these)
        self.ticks = 0  # batch steps taken by the last run (each steps every busy slot once)
        self.slot_steps = 0  # simulation steps taken by the last run (the busy slots summed over its batch steps)
        self.busy_ticks = None  # batch steps of the last run by the number of busy slots (index: busy slots)
        self.dwells = 0  # dwells (FRF points, refinement points included) the last run completed

    def built(self, job):
        key = (job.bridge_parameters, job.device, job.shaker, job.controller == LOCKED, job.damper == "mr")
        if key not in self._built:
            built = build_model(job.bridge_parameters, job.device, job.shaker, job.settings,
                                locked=job.controller == LOCKED)
            # x_d, xdot_d from the state; the accelerometer from qacc where that is MuJoCo's sensor to the bit
            # (accelerometer_from_qacc), else from the sensor stage
            if accelerometer_from_qacc(built):
                built.model.opt.disableflags |= int(mujoco.mjtDisableBit.mjDSBL_SENSOR)
            # no constraint row can arise: the constraint stage is skipped (the same trajectory, bit for bit)
            if constraint_free(built.model):
                built.model.opt.disableflags |= int(mujoco.mjtDisableBit.mjDSBL_CONSTRAINT)
            self._built[key] = built
        return self._built[key]

    def run(self, tasks: deque, failures: dict | None = None) -> None:
        """Runs every task of the queue (tasks may append more) to completion, one tick at a time per process
        (twin.engine.tick.LOCK: the event handlers find this run).

        A SimulationError of a slot (its MR-STMD left the travel, a displacement diverged, MuJoCo warned) is
        raised, unless ``failures`` is a dict: then the job's tasks are dropped (the slot's and every other
        slot's and queued task of the same job object), ``failures[id(job)]`` gets the error, and the other
        jobs run on."""
        with tick_module.LOCK:
            self._run(tasks, failures)

    def _run(self, tasks: deque, failures: dict | None = None) -> None:
        n = min(self.slots, len(tasks))
        first = tasks[0][0]
        built = self.built(first)
        model = built.model
        # A second thread pays from about four simulations on; below, its synchronisation costs more. Never more
        # threads than the cores this process may use: the batch's threads meet at every step, and one that waits
        # for a core makes every step wait (two threads on one core: 2.3 x the time and the CPU, docs/speed.md).
        threads = min(self.nthread, n // 4, available_workers())
        b = mujoco_batch.Batch(model, nsim=n, nthread=max(1, threads), persistent=True)
        self.batch = b
        slot_models = [model] * n
        h = model.opt.timestep
        qpos, qvel, ctrl, sim_time = b.bind("qpos"), b.bind("qvel"), b.bind("ctrl"), b.bind("time")
        # the accelerometer: qacc[deck] + qacc[armature] (exactly MuJoCo's sensor here), else MuJoCo's sensor + 0
        from_qacc = accelerometer_from_qacc(built)
        if from_qacc:
            qacc = b.bind("qacc")
            acceleration, acceleration_part, columns = qacc, qacc, (built.deck_dof, built.armature_dof)
        else:
            acceleration, acceleration_part = b.bind("sensordata"), np.zeros((n, 1))
            columns = (built.sensor_armature_acceleration, 0)
        index = plant_index(built, *columns)
        clock = np.zeros((n, len(COLUMNS["plant.clock"])))
        clock[:, _TIMESTEP] = h
        # the tick's plant group: the callback reads qpos, qvel, ctrl and the accelerometer through each simulation's
        # MjData (twin.engine.tick's batch callback), the table only their number of columns
        plant = Plant(*(np.empty((1, a.shape[1])) for a in (qpos, qvel, ctrl, acceleration)),
                      np.empty((1, qacc.shape[1])) if from_qacc else acceleration_part, clock, index)
        controller = VectorisedController(n)
        chain = _Chain(n, any(job.damper == "mr" for job, _ in tasks))
        chain.acceleration = (acceleration[:, columns[0]], acceleration_part[:, columns[1]])
        shaker_values = np.zeros((n, len(COLUMNS["shaker.values"])))
        shaker_values[:, _KNOWN_FREQUENCY] = np.nan
        shaker = Shaker(shaker_values, np.zeros((3, 0, n)))  # the harmonic drive: the terms from each slot's phase
        run = TickRun(controller.controllers, None, None, shaker, chain.supervisors)
        table = batch_table(n)  # the tick's table and the simulations' MjData (twin.engine.tick's batch callback)
        offsets = mjdata_offsets()
        table[QPOS_OFFSET], table[QVEL_OFFSET], table[CTRL_OFFSET] = offsets["qpos"], offsets["qvel"], offsets["ctrl"]
        if from_qacc:
            table[ACCELERATION_OFFSET], table[ACCELERATION_PART_OFFSET] = offsets["qacc"], offsets["qacc"]
        else:
            table[ACCELERATION_OFFSET] = offsets["sensordata"]

        written = []  # the arrays the table holds, in FIELD_SLOT's order (kept alive while the table points at them)

        def groups():
            """The tick's table over the current arrays (the laws' rows, the faults and the noise grow); written
            again only where an array was replaced (a block end mostly changes none)."""
            run.law_group = Law(controller.kernels, controller.parameters, controller.state, controller.signals)
            run.safety_group = chain.safety()
            current = {"plant": plant, "law": run.law_group, "chain": chain.chain(), "safety": run.safety_group,
                       "shaker": shaker, "tables": chain.tables(), "logs": logs, "events": run.events}
            arrays = [getattr(current[group], name) for group, name in FIELD_SLOT]
            if len(arrays) == len(written) and all(a is b for a, b in zip(arrays, written)):
                return
            fill_table(table, current, contiguous=True)
            written[:] = arrays

        # logs: a ring of the last `length` steps of every slot (long enough for any evaluation window)
        length = 8
        slot_task = [None] * n
        slot_job = [None] * n
        request = [None] * n
        block_steps = np.zeros(n, dtype=np.int64)
        block_end = np.full(n, np.iinfo(np.int64).max)
        block_starts = [[] for _ in range(n)]
        amplitudes = [[] for _ in range(n)]
        dwell = [0.0] * n
        verdict = [None] * n  # the criterion of each slot's dwell (SteadyStateCriterion.for_predicted_start)
        active = np.zeros(n, dtype=bool)
        logs = None
        step = 0
        warnings = b.warning

        def start_dwell(s, dwell_request):
            job = slot_job[s]
            f = dwell_request.frequency_hz
            model_s = self.built(job).model
            if dwell_request.start is not None and model_s is not slot_models[s]:
                slot_models[s] = model_s  # the job's model (bridge preset, MR-STMD locked or not)
                b.set_models(slot_models)
            predicted = None
            if dwell_request.start is _PREDICTED:  # as TwinPlant.start_in_steady_state
                slot_controller = make_controller(job)
                predicted = dwell_request.prediction
                if predicted is None:
                    dwell_request.start = _RESET
                else:
                    b.reset(ids=[s], stage=_NONE)
                    if predicted.law is not None:  # C1-C3 on the 2-DOF's limit cycle, as it is there
                        controller.restore(s, predicted.law)
                    else:
                        controller.assign(s, slot_controller, steady_state=(predicted.angular_frequency,
                                                                            predicted.stroke_amplitude))
                    chain.assign(s, job, controller.slot_controller(s))
                    shaker_values[s, _PHASE] = 0.0
                    set_steady_state(self.built(job), qpos[s], qvel[s], predicted, job.force_amplitude,
                                     job.shaker.shaking_mass, job.tmd.lever_arm)
                    b.forward(ids=[s], stage=_VEL)
            fw = job.force_amplitude if dwell_request.force_amplitude is None else dwell_request.force_amplitude
            if dwell_request.start is _RESET:
                b.reset(ids=[s], stage=_NONE)
                controller.assign(s, make_controller(job))
                chain.assign(s, job, controller.slot_controller(s))
                shaker_values[s, _PHASE] = 0.0
                ms = job.shaker.shaking_mass
                omega = _TWO_PI * f
                # TwinPlant._start_shaker: the armature on its steady trajectory, deck at rest
                qvel[s, built.armature_dof] = fw / (ms * omega) * math.cos(0.0)
                qpos[s, built.armature_qpos] = fw / (ms * omega**2) * math.sin(0.0)
                b.forward(ids=[s], stage=_VEL)
            elif dwell_request.start is not None and predicted is None:
                state, slot_phase, control_state, chain_state = dwell_request.start
                b.state[s] = state
                shaker_values[s, _PHASE] = slot_phase
                controller.restore(s, control_state)
                chain.restore(s, chain_state, controller.slot_controller(s), job)
                b.forward(ids=[s], stage=_VEL)
            ms = job.shaker.shaking_mass
            omega = _TWO_PI * f
            stroke_amplitude = fw / (ms * omega**2)
            wc = _TWO_PI * job.shaker.centering_frequency
            pg = ms * wc * wc
            vg = ms * 2 * job.shaker.centering_damping_ratio * wc
            v = shaker_values[s]
            v[_FEED_FORWARD] = -ms * stroke_amplitude * omega * omega
            v[_POSITION_GAIN], v[_VELOCITY_GAIN] = pg, vg
            v[_TARGET_POSITION] = pg * stroke_amplitude
            v[_TARGET_VELOCITY] = vg * stroke_amplitude * omega
            v[_PHASE_STEP] = omega * h
            v[_HALF_PHASE_STEP] = 0.5 * (omega * h)
            v[_KNOWN_FREQUENCY] = omega
            chain.set_damper(s, job)
            controller.set_known_frequency(s, omega)
            request[s] = dwell_request
            verdict[s] = job.criterion if predicted is None else job.criterion.for_predicted_start()
            amplitudes[s] = []
            dwell[s] = 0.0
            remaining[s] = dwell_request.fixed_steps or 0
            run_start[s] = float(sim_time[s])
            clock[s, _START], clock[s, _TICKS] = sim_time[s], 0.0  # a run's clock (a fixed run: one run)
            start_block(s)

        def start_block(s):
            f = request[s].frequency_hz
            steps = int(round(block_duration(f, slot_job[s].criterion) / h))
            if request[s].fixed_steps is not None:  # a run of fixed length, in blocks the ring holds
                steps = min(int(remaining[s]), length - 1)
            else:  # each block is one TwinPlant.run: its clock starts at the block
                clock[s, _START], clock[s, _TICKS] = sim_time[s], 0.0
            block_steps[s] = steps
            block_end[s] = step + steps
            clock[s, _LOG_ROW] = step % length  # the slot ticks in step with the others from here
            block_starts[s].append(float(sim_time[s]))
            del block_starts[s][:-slot_job[s].criterion.longest_window]
            chain.reserve(s, steps)

        def next_task(s):
            """Gives slot s the next task (or leaves it idle); returns whether it got one."""
            while tasks:
                job, generator = tasks.popleft()
                slot_task[s], slot_job[s] = generator, job
                try:
                    dwell_request = next(generator)
                except StopIteration:
                    continue
                start_dwell(s, dwell_request)
                active[s] = True
                return True
            slot_task[s] = slot_job[s] = None
            active[s] = False
            chain.idle(s)  # an idle slot reads no sensors
            block_end[s] = np.iinfo(np.int64).max
            return False

        def rows(s, count):
            return (step - count + np.arange(count)) % length

        def check_block(s, steps):
            """The divergence and travel checks of the slot's last ``steps`` steps; returns their x1."""
            index = rows(s, steps)
            x1, stroke = log_x1[index, s], log_xd[index, s]
            block_start = block_starts[s][-1]
            check_divergence(lambda k: block_start + k * h, {"deck displacement x1": x1, "stroke x_d": stroke},
                             slot_job[s].settings.divergence_limit, f" at {request[s].frequency_hz:g} Hz")
            check_travel(lambda k: block_start + k * h, stroke, slot_job[s].tmd,
                         f" at {request[s].frequency_hz:g} Hz")
            return x1

        def check_warnings(s):
            counts = warnings[s, :, 1]  # (the batch's mjWarningStat of each simulation: lastinfo, number)
            if counts.any():
                warned = [(mujoco.mjtWarning(i).name, int(number)) for i, number in enumerate(counts) if number]
                raise SimulationError(f"MuJoCo warned in {slot_job[s]!r} at {request[s].frequency_hz:g} Hz: {warned}; "
                                      "the simulation is unstable")

        def deliver(s, outcome):
            """Gives the slot's task the outcome of its request; starts its next request or task."""
            try:
                dwell_request = slot_task[s].send(outcome)
            except StopIteration:
                next_task(s)
                return
            start_dwell(s, dwell_request)

        def window_of(s, index):
            """The plant's logged signals of slot s at the ring rows ``index``."""
            return {"deck_displacement": log_x1[index, s], "stroke": log_xd[index, s],
                    "damper_force": log_force[index, s], "disturbing_force": log_disturbing[index, s],
                    "stop_force": log_stop[index, s]}

        def end_run_block(s):
            """A block of a fixed run (RecordTask): the phase is reduced only at the run's end, as TwinPlant.run."""
            steps = int(block_steps[s])
            check_block(s, steps)
            remaining[s] -= steps
            if remaining[s] > 0:
                start_block(s)
                return
            shaker_values[s, _PHASE] = math.fmod(shaker_values[s, _PHASE], _TWO_PI)
            check_warnings(s)
            window = None
            if request[s].keep_window:
                count = int(request[s].fixed_steps)
                index = rows(s, count)
                window = {"time": run_start[s] + np.arange(count) * h, **window_of(s, index),
                          "stroke_velocity": log_vd[index, s], "law": copy.deepcopy(controller.slot_controller(s))}
                if chain.real[s]:
                    window.update(chain.record(s, index))
            block_starts[s].clear()
            deliver(s, _Outcome(None, None, window))

        def fail(s, error):
            """Drops every task of slot s's job after its SimulationError (``failures``), or raises it."""
            job = slot_job[s]
            if failures is None or not any(job is curve_job for curve_job in curve_jobs):
                raise error
            failures[id(job)] = " ".join(str(error).split())
            kept = [(j, g) for j, g in tasks if j is not job]
            tasks.clear()
            tasks.extend(kept)
            for other in range(n):
                if slot_job[other] is job:
                    block_starts[other].clear()
                    next_task(other)

        def end_block(s):
            try:
                _end_block(s)
            except SimulationError as error:
                fail(s, error)

        def _end_block(s):
            if request[s].fixed_steps is not None:
                end_run_block(s)
                return
            steps = int(block_steps[s])
            block = block_duration(request[s].frequency_hz, slot_job[s].criterion)
            shaker_values[s, _PHASE] = math.fmod(shaker_values[s, _PHASE], _TWO_PI)
            x1 = check_block(s, steps)
            dwell[s] += block
            amplitudes[s].append(_amplitude(x1))
            done, steady, blocks = block_verdict(amplitudes[s], dwell[s], block, verdict[s])
            if not done:
                start_block(s)
                return
            check_warnings(s)
            index = rows(s, steps * blocks)
            start_times = block_starts[s][-blocks:]
            window = {"time": np.concatenate([t0 + np.arange(steps) * h for t0 in start_times]), **window_of(s, index)}
            job = slot_job[s]
            point = window_point(request[s].frequency_hz, job.force_amplitude, job.bridge_parameters.modal_stiffness,
                                 dwell[s], steady, controller=controller.slot_controller(s),
                                 block_amplitudes=amplitudes[s][-blocks:], travel=job.tmd.travel, **window)
            if chain.real[s]:  # eq. (28) from the measured signals, as in the experiments (twin.studies.experiment)
                point = chain.measured_point(s, point, index, job)
            snapshot = (b.state[s].copy(), float(shaker_values[s, _PHASE]), controller.snapshot(s), chain.snapshot(s))
            block_starts[s].clear()
            self.dwells += 1
            deliver(s, _Outcome(point, snapshot, window if request[s].keep_window else None))

        # the ring must hold the longest evaluation window of any task (refinements stay inside the grid)
        length = 0
        for job in {job for job, _ in tasks}:
            grid = job.frequencies
            longest = max(int(round(block_duration(f, job.criterion) / h)) for f in grid)
            slowest = int(math.ceil(1.0 / (grid[0] * h)))  # one period more covers frequencies between grid points
            length = max(length, job.criterion.longest_window * (longest + slowest) + 1)
        length = max(length, self.record_steps + 1)  # and the longest record of a RecordTask
        chain.length = length
        remaining = np.zeros(n, dtype=np.int64)
        run_start = np.zeros(n)
        chain.allocate_logs(length)
        logs = Logs(np.zeros((len(PLANT_LOG), length, n)), chain.log)
        log_x1, log_xd, log_vd = (logs.plant[PLANT_LOG.index(name)] for name in ("deck_displacement", "stroke",
                                                                                  "stroke_velocity"))
        log_force, log_disturbing = logs.plant[PLANT_LOG.index("damper_force")], logs.plant[PLANT_LOG.index("disturbing_force")]
        log_stop = logs.plant[PLANT_LOG.index("stop_force")]
        with run, _callback_on(b, table, (qpos, qvel, ctrl, acceleration)):  # raises what an event handler raised
            for s in range(n):
                next_task(s)
            curve_jobs = self.curve_jobs  # the FRF curves' jobs (a failure of an extra task always raises)
            ids = None  # all slots; else the int32 ids of the active ones
            step_batch = b._b.step  # the C call behind Batch.step, given ids validated once per change
            next_event = int(block_end.min())
            # the busy slots change only at block ends: counted there, and the simulation steps summed per stretch
            busy, slot_steps, counted_to = int(np.count_nonzero(active)), 0, 0
            busy_ticks = np.zeros(n + 1, dtype=np.int64)
            groups()
            while busy:
                # the busy slots' steps up to the next block end, each tick in its step (the control callback)
                failed = step_batch(ids, next_event - step, _VEL)
                if run.error is not None:
                    break
                if failed:
                    b._check(ids, failed)
                step = next_event
                slot_steps += busy * (step - counted_to)
                busy_ticks[busy] += step - counted_to
                counted_to = step
                for s in np.flatnonzero(block_end == step):
                    if block_end[s] == step:  # (a failure may have given the slot a new task meanwhile)
                        end_block(int(s))
                for s in np.flatnonzero(~active):  # tasks queued since (refinements) go to idle slots
                    if not tasks:
                        break
                    next_task(int(s))
                next_event = int(block_end.min())
                ids = None if active.all() else np.flatnonzero(active).astype(np.int32)
                busy = int(np.count_nonzero(active))
                groups()  # (the laws' rows, the faults and the noise may have grown)
        self.ticks, self.slot_steps, self.busy_ticks = step, slot_steps, busy_ticks


@contextlib.contextmanager
def _callback_on(b, table: np.ndarray, arrays):
    """The batch's control callback (twin.engine.tick.batch_callback) installed on the batch table ``table`` of the
    batch ``b`` while inside, the MjData of its simulations found first (:func:`_discover`; ``arrays``: the bound
    qpos, qvel, ctrl and accelerometer arrays), MuJoCo's stage timers off (twin.engine.tick.control_callback; the
    caller holds twin.engine.tick.LOCK)."""
    callback, cell = batch_callback()
    with control_callback(callback):
        cell[0] = table.ctypes.data
        try:
            _discover(b, table, arrays)
            yield
        finally:
            cell[0] = 0


def _discover(b, table: np.ndarray, arrays) -> None:
    """Writes the address of every simulation's MjData into the batch table (``mj_forward`` of one simulation at a
    time calls the callback once, which records it), and checks each pointer the callback will read against the
    batch's arrays of that simulation, from distinct states; the states are put back after. Raises RuntimeError
    where one differs."""
    n, state = b.nsim, b.state.copy()
    qpos, qvel, ctrl, acceleration = arrays
    for k, array in enumerate((qpos, qvel, ctrl)):  # every value of every array and simulation a value of its own
        array += 1e-3 * ((k + 1) * np.arange(1, n + 1)[:, None] + 1e-3 * np.arange(array.shape[1]) / (k + 1))
    table[DISCOVERING] = 1
    datas = table[BATCH_DATA:BATCH_DATA + n]
    try:
        for s in range(n):
            table[DISCOVERED] = 0
            b.forward(ids=[s])
            datas[s] = table[DISCOVERED]
    finally:
        table[DISCOVERING] = 0
    for s in range(n):
        for slot, array in zip((QPOS_OFFSET, QVEL_OFFSET, CTRL_OFFSET, ACCELERATION_OFFSET), arrays):
            pointer = ctypes.c_int64.from_address(int(datas[s]) + int(table[slot])).value if datas[s] else 0
            read = np.ctypeslib.as_array((ctypes.c_double * array.shape[1]).from_address(pointer)) if pointer else None
            if read is None or not np.array_equal(read, array[s]):
                datas[:] = 0
                raise RuntimeError(f"the batch's simulation {s}: its MjData's arrays are not where mujoco "
                                   f"{mujoco.__version__}'s mjData has them (twin.engine.batch.mjdata_offsets)")
    if len(set(datas.tolist())) != n:
        datas[:] = 0
        raise RuntimeError("the batch's simulations do not have an MjData each (mujoco.batch.Batch(persistent=True))")
    b.state[:] = state


def constraint_free(model) -> bool:
    """Whether no step of ``model`` can make a constraint row (MuJoCo's nefc = 0 at every state), so that
    disabling the constraint stage (mjDSBL_CONSTRAINT) leaves every trajectory the same to the bit: contacts
    disabled, no equality active (the batch never switches one on: the locked MR-STMD is a model of its own),
    no joint or tendon limit, no friction loss, no flex. The batch steps the twin's plain model so (docs/speed.md);
    tests/test_batch.py holds its points to TwinPlant's bit for bit."""
    return (bool(model.opt.disableflags & int(mujoco.mjtDisableBit.mjDSBL_CONTACT)) and not np.any(model.eq_active0)
            and not np.any(model.jnt_limited) and not np.any(model.tendon_limited)
            and not np.any(model.dof_frictionloss) and not np.any(model.tendon_frictionloss) and model.nflex == 0)


#: The MjData arrays the batch's control callback reads and writes through their pointers (twin.engine.tick).
DATA_POINTERS = ("qpos", "qvel", "ctrl", "qacc", "sensordata")
_OFFSETS = {}  # per MuJoCo version: the byte offsets of DATA_POINTERS in mjData


def mjdata_offsets() -> dict:
    """The byte offsets in MuJoCo's ``mjData`` struct of the pointers :data:`DATA_POINTERS`: qpos's found in an
    MjData of a probe model (the word holding its qpos array's address, followed by the one holding its qvel's), the
    others from their places after it in the struct (mujoco.introspect: pointers, 8 bytes each), every one checked
    against the probe's arrays. Raises RuntimeError where the struct does not have that layout."""
    if mujoco.__version__ not in _OFFSETS:
        fields = structs.STRUCTS["mjData"].fields
        names = [f.name for f in fields]
        first, last = names.index("qpos"), max(names.index(name) for name in DATA_POINTERS)
        if not all(isinstance(f.type, ast_nodes.PointerType) for f in fields[first:last + 1]):
            raise RuntimeError(f"mujoco {mujoco.__version__}: mjData's {', '.join(DATA_POINTERS)} are not in one run of "
                               "pointers; the batch engine cannot read them")
        probe = mujoco.MjData(mujoco.MjModel.from_xml_string(_PROBE_MODEL))
        pointers = {name: getattr(probe, name).ctypes.data for name in DATA_POINTERS}
        qpos = _pointer_pair(probe._address, pointers["qpos"], pointers["qvel"])
        offsets = {name: qpos + 8 * (names.index(name) - first) for name in DATA_POINTERS} if qpos is not None else {}
        if not offsets or any(ctypes.c_int64.from_address(probe._address + offsets[name]).value != pointers[name]
                              for name in DATA_POINTERS):
            raise RuntimeError(f"mujoco {mujoco.__version__}: mjData's pointers {', '.join(DATA_POINTERS)} not found "
                               f"in the first {_PROBE_BYTES} bytes of its struct; the batch engine cannot read them")
        _OFFSETS[mujoco.__version__] = offsets
    return dict(_OFFSETS[mujoco.__version__])


# a model with every array of DATA_POINTERS of a size of its own (nq 2, nv 2, nu 1, nsensordata 3)
_PROBE_MODEL = """<mujoco><worldbody><body><joint name="slide" type="slide"/><joint name="hinge" type="hinge"/>
<geom size="0.1"/><site name="site"/></body></worldbody><actuator><motor joint="slide"/></actuator>
<sensor><accelerometer site="site"/></sensor></mujoco>"""
_PROBE_BYTES = 1 << 20  # where the search for qpos's pointer ends


def _pointer_pair(address: int, first: int, second: int) -> int | None:
    """The byte offset from ``address`` of the first of two consecutive int64 words holding ``first`` and
    ``second``, read page by page (each page read holds bytes of the struct searched, so every read is mapped
    memory); None if not within :data:`_PROBE_BYTES`."""
    page, start, previous = mmap.PAGESIZE, address, np.zeros(0, dtype=np.int64)
    while start - address < _PROBE_BYTES:
        end = (start // page + 1) * page
        read = np.concatenate([previous, np.ctypeslib.as_array((ctypes.c_int64 * ((end - start) // 8)).from_address(start))])
        found = np.flatnonzero((read[:-1] == first) & (read[1:] == second))
        if len(found):
            return start - address + 8 * (int(found[0]) - len(previous))
        previous, start = read[-1:], end
    return None


def accelerometer_from_qacc(built) -> bool:
    """Whether the shaker's accelerometer (its vertical component, which the sensors read) is qacc[deck] +
    qacc[armature] bit for bit, so the batch's models can skip MuJoCo's sensor stage (an mj_rnePostConstraint
    every step): no gravity, and the armature on a vertical slide on a body that moves only with the deck's
    vertical slide. MuJoCo's recursion then adds the two accelerations, the other terms of the accelerometer
    being exact zeros (tests/test_batch_mr.py checks the identity on the stepped model)."""
    m = built.model
    slide = int(mujoco.mjtJoint.mjJNT_SLIDE)
    if np.any(m.opt.gravity != 0.0):
        return False
    deck_joint, arm_joint = int(m.dof_jntid[built.deck_dof]), int(m.dof_jntid[built.armature_dof])
    for j in (deck_joint, arm_joint):
        if m.jnt_type[j] != slide or not np.array_equal(m.jnt_axis[j], [0.0, 0.0, 1.0]):
            return False
    body = int(m.jnt_bodyid[arm_joint])
    chain = []
    while body != 0:
        chain.append(body)
        body = int(m.body_parentid[body])
    joints = [j for b in chain for j in range(m.body_jntadr[b], m.body_jntadr[b] + m.body_jntnum[b])]
    if sorted(joints) != sorted([deck_joint, arm_joint]):
        return False
    site = m.sensor_objid[m.sensor("shaker/armature_acceleration").id]
    return (int(m.site_bodyid[site]) == int(m.jnt_bodyid[arm_joint]) and np.array_equal(m.site_quat[site], [1, 0, 0, 0])
            and all(np.array_equal(m.body_quat[b], [1, 0, 0, 0]) for b in chain))


class _Chain:
    """Every slot's damper and its chain, as twin.engine.tick's ``chain``, ``safety`` and ``tables`` groups: the ideal
    damper's and the rotor's values, and with the real damper its devices (twin.engine.measured.mr_devices: sensors,
    force tracking, MR damper) as rows, the sensors' noise as one table of the seed's stream
    (twin.plant.sensors.noise_block; every slot restarts it at a reset, as SensorSuite.reset), the faults
    (FrfJob.faults) and the fail-safe supervisor (with its Python object per slot, whose restart resets the slot's
    force tracking and law), and the chain's logs for eq. (28) and the records."""

    _LOG = CHAIN_LOG

    def __init__(self, n: int, on: bool):
        self.on, self.n = on, n
        probe_tracking, probe_damper, probe_sensors = self._devices(None) if on else (None, None, None)
        self.flags = np.zeros((n, len(COLUMNS["chain.flags"])), dtype=np.int64)
        self.values = np.zeros((n, len(COLUMNS["chain.values"])))
        self.tracking_rows = np.zeros((n, probe_tracking.row.size if on else 1))
        self.tracking_states = np.zeros((n, probe_tracking.state.size if on else 1))
        self.damper_rows = np.zeros((n, probe_damper.row.size if on else 1))
        self.damper_states = np.zeros((n, probe_damper.state.size if on else _LAST_FORCE + 1))
        self.sensor_rows = np.zeros((n, probe_sensors.row.size if on else 1))
        self.sensor_states = np.zeros((n, probe_sensors.state.size if on else 1))
        self.currents, self.coulomb_forces = probe_tracking.bingham.tables if on else (np.zeros(2), np.ones(2))
        self.seed = probe_sensors.seed if on else 0
        self._rng = np.random.default_rng(self.seed)
        self.noise = noise_block(self._rng) if on else np.zeros((1, 4))
        self.safety_flags = np.zeros((n, len(COLUMNS["safety.flags"])), dtype=np.int64)
        self.safety_values = np.zeros((n, len(COLUMNS["safety.values"])))
        self.supervisor_rows = np.zeros((n, len(_SUPERVISOR_PARAMETERS)))
        self.supervisor_states = np.zeros((n, len(_SUPERVISOR_STATE)))
        self.supervisors = [None] * n  # the slots' FailSafeSupervisors (their events: twin.engine.tick.TickRun)
        self._allocate_faults(1)
        self._fault_rng = np.random.default_rng(self.seed)
        self.fault_noise = np.zeros(0)
        self._fault_noise_zero = np.zeros(1)
        self.allocate_logs(1)
        self.length = 1
        self.acceleration = None  # the plant's accelerometer source (the batch's qacc or sensordata), for snapshots

    @property
    def real(self) -> np.ndarray:
        """Whether each slot runs the real damper's chain (a view of its flags)."""
        return self.flags[:, _REAL]

    def chain(self) -> Chain:
        return Chain(self.flags, self.values, self.sensor_rows, self.sensor_states, self.tracking_rows,
                     self.tracking_states, self.damper_rows, self.damper_states)

    def safety(self) -> Safety:
        return Safety(self.safety_flags, self.safety_values, self.supervisor_rows, self.supervisor_states,
                      self.fault_tables, self.fault_held)

    def tables(self) -> Tables:
        return Tables(self.noise, self.fault_stream(), self.currents, self.coulomb_forces)

    def _allocate_faults(self, width: int) -> None:
        """Makes room for ``width`` faults per slot (the rows already there kept)."""
        tables, held = np.zeros((self.n, width, len(_FAULT_COLUMNS))), np.zeros((self.n, width))
        if hasattr(self, "fault_tables"):
            old = self.fault_tables.shape[1]
            tables[:, :old], held[:, :old] = self.fault_tables, self.fault_held
        self.fault_tables, self.fault_held = tables, held

    def fault_stream(self):
        """The noise bursts' flat stream (at least as long as any slot's fault count when there is none)."""
        if self.fault_noise.size >= self.fault_tables.shape[1]:
            return self.fault_noise
        if self._fault_noise_zero.size < self.fault_tables.shape[1]:
            self._fault_noise_zero = np.zeros(self.fault_tables.shape[1])
        return self._fault_noise_zero

    @staticmethod
    def supervisor_trips_of(snapshot) -> tuple | None:
        """(trips, cause code) of a slot's supervisor in a :meth:`snapshot`, None where it has none."""
        flags, supervisor_state = snapshot[_SNAPSHOT.index("safety_flags")], snapshot[_SNAPSHOT.index("supervisor_states")]
        if not flags[_SUPERVISED]:
            return None
        return int(supervisor_state[_TRIPS]), int(supervisor_state[_CAUSE])

    @staticmethod
    def _devices(job):
        if job is None:
            return mr_devices(SimulationSettings(), NoControl())
        return mr_devices(job.settings, make_controller(job), damper_parameters=job.damper_parameters)

    def allocate_logs(self, length: int) -> None:
        self.log = np.zeros((len(CHAIN_LOG), length if self.on else 1, self.n))

    def record(self, s: int, index) -> dict:
        """The real damper's signals of slot s at the ring rows ``index`` (a RecordTask's record)."""
        log = self.log
        return {name: log[CHAIN_LOG.index(key), index, s] for name, key in (
            ("desired_force", "desired_force"), ("clipped_force", "clipped_force"),
            ("current_command", "current_command"), ("coil_current", "coil_current"),
            ("measured_damper_force", "measured_damper_force"),
            ("measured_deck_displacement", "measured_deck_displacement"),
            ("measured_shaker_acceleration", "measured_shaker_acceleration"))}

    def set_damper(self, s: int, job) -> None:
        """The job's ideal damper (F0, the rated force) and rotor (-L, a classical TMD's explicit half of its oil
        damper, twin.plant.model) in slot s."""
        v = self.values[s]
        v[_RESIDUAL] = job.residual_force
        v[_FORCE_LIMIT] = kernel_force_limit(job.force_limit)
        v[_TORQUE_PER_FORCE] = -job.tmd.lever_arm
        v[_HALF_OIL] = 0.5 * job.device.viscous_damping
        set_device_values(v, job.tmd)

    def idle(self, s: int) -> None:
        """Slot s has no task: it reads no sensors."""
        self.flags[s, _REAL] = 0
        self.supervisors[s] = None
        self.safety_flags[s, _SUPERVISED] = 0

    def assign(self, s: int, job, law) -> None:
        """Slot s starts the job from rest (its devices reset; ``law``: the slot's law, which a restart resets)."""
        real = job.damper == "mr"
        self.flags[s] = 0
        self.flags[s, _REAL] = real
        self.flags[s, _FRESH] = 1  # the accelerometer reads 0 at the first tick, as MuJoCo's reset sensordata
        self.values[s] = 0.0
        self.safety_flags[s] = 0
        self.supervisors[s] = None
        if not real:
            return
        tracking, damper, sensors = self._devices(job)
        if sensors.seed != self.seed:
            raise ParameterError(f"the batch engine runs one noise seed; got {sensors.seed} and {self.seed}")
        self.tracking_rows[s], self.tracking_states[s] = tracking.row, tracking.state
        self.damper_rows[s], self.damper_states[s] = damper.row, damper.state
        self.sensor_rows[s], self.sensor_states[s] = sensors.row, sensors.state
        faults = job_faults(job, seed=sensors.seed)  # the FaultSet of make_mr_plant: its table, reset state
        count = 0 if faults is None else len(faults.faults)
        if count > self.fault_tables.shape[1]:
            self._allocate_faults(count)
        f = self.safety_flags[s]
        f[_FAULT_COUNT] = count
        self.fault_tables[s] = 0.0
        self.fault_tables[s, :count] = faults.table if count else 0.0
        self.fault_held[s] = 0.0
        self.safety_values[s, _FAULT_RANGE] = faults.stroke_range if count else 0.0
        f[_FAULT_BURSTS] = count > 0 and any(fault.kind == "noise_burst" for fault in faults.faults)
        self._supervise(s, job, law)

    def _supervise(self, s: int, job, law) -> None:
        """Slot s's fail-safe supervisor (job_supervisor), its restart resetting the slot's force tracking and law."""
        supervisor = job_supervisor(job, restart=self._restart(s, law))
        self.safety_flags[s, _SUPERVISED] = supervisor is not None
        self.supervisors[s] = supervisor
        if supervisor is not None:
            self.supervisor_rows[s], self.supervisor_states[s] = supervisor.row, supervisor.state
            supervisor.row, supervisor.state = self.supervisor_rows[s], self.supervisor_states[s]

    def _restart(self, s: int, law):
        def restart():  # ForceTrackingController.reset: its state and its law's
            self.tracking_states[s] = 0.0
            law.reset()
        return restart

    def reserve(self, s: int, steps: int) -> None:
        """Makes the noise table long enough for slot s's next ``steps`` ticks (and the noise bursts' stream)."""
        flags = self.safety_flags[s]
        if self.real[s] and flags[_FAULT_BURSTS]:
            needed = (int(flags[_FAULT_NOISE_ROW]) + steps) * int(flags[_FAULT_COUNT])
            if needed > self.fault_noise.size:  # the FaultSet's draws, in its order (one generator, sequential)
                grow = max(needed, 2 * self.fault_noise.size) - self.fault_noise.size
                self.fault_noise = np.concatenate([self.fault_noise, self._fault_rng.standard_normal(grow)])
        if self.real[s]:
            needed = int(self.flags[s, _NOISE_ROW]) + steps
            if needed > len(self.noise):
                blocks = [self.noise]
                total = len(self.noise)
                while total < max(needed, 2 * len(self.noise)):
                    blocks.append(noise_block(self._rng))
                    total += len(blocks[-1])
                self.noise = np.concatenate(blocks)

    def snapshot(self, s: int):
        """Slot s's damper and chain (every row of the groups) and the accelerometer's held reading (the shaker's
        acceleration of the last step, which the next tick reads; qacc is an output of the batch, not state), as
        TwinPlant.snapshot."""
        held = self.values[s, _HELD_ACCELERATION] if self.flags[s, _FRESH] else \
            self.acceleration[0][s] + self.acceleration[1][s]
        return tuple(getattr(self, name)[s].copy() for name in _SNAPSHOT) + (float(held),)

    def restore(self, s: int, snapshot, law, job) -> None:
        """Restores a snapshot: the slot's first tick then reads the held accelerometer reading."""
        *state, held = snapshot
        for name, value in zip(_SNAPSHOT, state):
            if name in ("fault_tables", "fault_held"):  # taken before the tables grew: their first rows
                if value.shape[0] > self.fault_tables.shape[1]:
                    self._allocate_faults(value.shape[0])
                getattr(self, name)[s] = 0.0
                getattr(self, name)[s, :len(value)] = value
            else:
                getattr(self, name)[s] = value
        self.flags[s, _FRESH] = 1
        self.values[s, _HELD_ACCELERATION] = held
        self.supervisors[s] = None
        if self.safety_flags[s, _SUPERVISED]:
            supervisor = job_supervisor(job, restart=self._restart(s, law))
            supervisor.row, supervisor.state = self.supervisor_rows[s], self.supervisor_states[s]
            supervisor.fallback = bool(self.supervisor_states[s, _FALLBACK_STATE])
            self.supervisors[s] = supervisor

    def measured_point(self, s: int, point, index, job):
        """The FRF point with its ratio from eq. (28) of the measured window (twin.engine.measured.measured_point)."""
        log = self.log
        window = SimpleNamespace(measured_deck_displacement=log[CHAIN_LOG.index("measured_deck_displacement"), index, s],
                                 measured_shaker_acceleration=log[CHAIN_LOG.index("measured_shaker_acceleration"),
                                                                  index, s])
        return measured_point(point, [window], job.bridge_parameters.modal_stiffness, job.shaker.shaking_mass)


#: A slot's rows in a _Chain snapshot, in order (and the held accelerometer reading after them).
_SNAPSHOT = ("flags", "values", "tracking_rows", "tracking_states", "damper_rows", "damper_states", "sensor_rows",
             "sensor_states", "safety_flags", "safety_values", "supervisor_rows", "supervisor_states", "fault_tables",
             "fault_held")


def _label(job) -> str:
    """The curve's name in the progress bars: the law as figures name it, with F0, the force limit and Fw (a
    batch mixes them)."""
    limit = "" if job.force_limit is None else f", limit {job.force_limit:g} N"
    label = law_label(job.controller, job.damping_gain, job.classical, gains_of(job),
                      context=design_context(job.tmd, job.design_bridge_parameters), **dict(job.law_parameters))
    return f"{label}, F0 {job.residual_force:g} N{limit}, " \
           f"Fw {job.force_amplitude:g} N"


def run_batch(jobs, extra_tasks=(), *, slots: int = DEFAULT_SLOTS, nthread: int = 2, segments: int | None = None,
              progress: bool = True, statistics: dict | None = None, failures: dict | None = None) -> list[FrfResult]:
    """Runs the stepped-sine FRFs of ``jobs`` (FrfJob, all with the same SimulationSettings and rotor model) and the
    single steady states and fixed runs ``extra_tasks`` (BatchTask, RecordTask) in one batch; returns the
    FrfResults in job order.

    Args:
      jobs: FrfJobs the engine supports (:func:`supports`).
      extra_tasks: BatchTasks and RecordTasks, filled in place (``task.outcome``).
      slots: simulations stepped together (at most; fewer when there are fewer tasks).
      nthread: threads of the batch (the machine's cores; at most the cores this process may use,
        twin.plant.parameters.available_workers).
      segments: contiguous segments each curve is split into (each starts from rest); default: enough
        to give every slot a segment, at least 8 grid points each.
      progress: a progress bar per curve on a terminal (tqdm; silent when stderr is not a terminal).
      statistics: a dict that, if given, receives ``ticks`` (batch steps, each stepping every busy slot once),
        ``slot_steps`` (simulation steps, refinement rounds included), ``slots`` (the batch's simulations),
        ``threads`` (its threads),
        ``dwells`` (points held, refinement points included), ``busy_ticks`` (batch steps by the number of busy
        slots), ``predictions_s`` and ``engine_s`` (wall times [s] of the grid's predicted starts and of the
        batch), for benchmarks/bench_twin.py and benchmarks/bench_sweep.py.
      failures: None (default): a curve's SimulationError (the MR-STMD left its travel, a displacement diverged,
        MuJoCo warned) ends the batch and is raised. A dict: that curve alone stops, its result is None and
        ``failures[i]`` holds the error's text for ``jobs[i]``; the other curves run on (an extra task's error
        is still raised).

    Each curve's ``refined_peaks`` highest interior maxima are refined as in :func:`twin.engine.jobs.run_frf`.
    """
    record_mujoco_warnings()  # a warning is recorded (mjData.warning counts it per simulation), not printed
    jobs, extra_tasks = list(jobs), list(extra_tasks)
    every = jobs + [t.job for t in extra_tasks]
    if not every:
        return []
    for job in every:
        require_one_mode(job.bridge_parameters, "the batch engine")  # its rows read the one-mode deck
        if not supports(job):
            raise ParameterError(f"the batch engine cannot run {job!r}; allowed: plant twin, damper ideal or mr, "
                                 "control_period = timestep")
    if len({job.settings for job in every}) != 1:
        raise ParameterError("the batch engine needs one SimulationSettings for all jobs of a call")
    if len({job.tmd.rotor_model for job in every}) != 1:  # the prototype rotor's hinge: another data layout
        raise ParameterError("the batch engine needs one rotor model for all jobs of a call")
    if int(slots) != slots or slots < 1:
        raise ParameterError(f"slots = {slots!r} is out of range; allowed: integer >= 1")
    # numpy's BLAS (OpenBLAS) starts threads of its own for the predictions' small solves, which then compete
    # with MuJoCo's threads for the two cores: measured, the C2 sweep 27.2 s with one BLAS thread against
    # 30.0 s, and the predictions in two processes slower than in one (15.5 s against 10.4 s) without it.
    with threadpool_limits(limits=1, user_api="blas"):
        return _run(jobs, extra_tasks, every, int(slots), int(nthread), segments, progress, statistics, failures)


def _run(jobs, extra_tasks, every, slots, nthread, segments, progress, statistics, failures=None):
    curves = [_Curve(job, _label(job), job.frequencies) for job in jobs]
    began = time.perf_counter()
    predictions = iter(_grid_predictions([c for c in curves if c.job.start == "predicted"], nthread))
    predicted = time.perf_counter() - began
    tasks = deque()
    priority = {}  # id(task generator) -> the point's predicted deck amplitude / the curve's largest one
    longest = {}  # id(task generator) -> a real-damper segment's longest dwell [s]
    for curve in curves:
        count = len(curve.frequencies)
        curve.points, curve.snapshots = [None] * count, [None] * count
        if curve.job.start == "predicted":  # every point a task of its own
            curve.predictions = next(predictions)
            curve.expected_ratio = np.array([math.inf if p is None else p.deck_amplitude for p in curve.predictions]) \
                * curve.job.bridge_parameters.modal_stiffness / curve.job.force_amplitude
            finite = curve.expected_ratio[np.isfinite(curve.expected_ratio)]
            share = curve.expected_ratio / finite.max() if finite.size and finite.max() > 0 else np.ones(count)
            for index in range(count):
                generator = _with_completion(curve, _point(curve, index), tasks, interior_maxima)
                tasks.append((curve.job, generator))
                priority[id(generator)] = float(share[index])
                curve.pending += 1
            continue
        parts = segments or default_segments(len(curve.frequencies), len(curves), slots)
        if segments is None and curve.job.damper == "mr":  # the real damper's long dwells: short chains
            parts = max(parts, math.ceil(count / REAL_SEGMENT_POINTS))
        # the segments of twin.engine.jobs.run_frf with `parts` workers
        bounds = np.cumsum([0] + [len(p) for p in np.array_split(np.arange(count), min(parts, count))])
        for start, stop in zip(bounds[:-1], bounds[1:]):
            generator = _with_completion(curve, _segment(curve, start, stop), tasks, interior_maxima)
            tasks.append((curve.job, generator))
            if curve.job.damper == "mr":
                longest[id(generator)] = (stop - start) * curve.job.criterion.max_dwell
            curve.pending += 1
    record_steps = 0
    for task in extra_tasks:
        if isinstance(task, RecordTask):  # runs of fixed durations, long: with the longest chains
            timestep = task.job.settings.timestep
            generator = _record(task, timestep)
            longest[id(generator)] = sum(duration for _, _, duration, _ in task.runs)
            record_steps = max([record_steps] + [int(round(d / timestep)) for _, _, d, keep in task.runs if keep])
        else:
            generator = _single(task)
        tasks.append((task.job, generator))
    # The slowest first: semi-active curves dwell longest. Within each kind, a curve's points from its highest
    # predicted amplitude down: the refinement rounds of the maxima wait for the points around them and are
    # sequential (each as long as its slowest point), so those points go first and the rounds then run beside
    # the rest of the grid (_with_completion). Every point is independent, so the order changes no result.
    # The real damper's segments go before all of them, the longest first: each is a chain of warm-started
    # points (up to 30-300 s each), so the longest chain decides when the batch ends.
    # (The generators keep this deque for later tasks.)
    order = {id(generator): rank for rank, (_, generator) in enumerate(tasks)}
    ordered = sorted(tasks, key=lambda t: (id(t[1]) not in longest, -longest.get(id(t[1]), 0.0),
                                           registry.get(t[0].controller).family in ("reference", "passive"), -priority.get(id(t[1]), 0.0),
                                           order[id(t[1])]))
    tasks.clear()
    tasks.extend(ordered)
    bars = _progress_bars(curves) if progress else []
    try:
        engine = _Engine(every[0].settings, slots, nthread)
        engine.record_steps = record_steps
        engine.curve_jobs = tuple(c.job for c in curves)
        failed = {} if failures is not None else None
        began = time.perf_counter()
        engine.run(tasks, failed)
        if statistics is not None:
            statistics.update(ticks=engine.ticks, slot_steps=engine.slot_steps,
                              slots=engine.batch.nsim if engine.batch is not None else 0,
                              threads=engine.batch.nthread if engine.batch is not None else 0, dwells=engine.dwells,
                              busy_ticks=engine.busy_ticks, predictions_s=predicted,
                              engine_s=time.perf_counter() - began)
    finally:
        for bar in bars:
            bar.close()
    results = []
    for i, c in enumerate(curves):
        if failed and id(c.job) in failed:
            failures[i] = failed[id(c.job)]
            results.append(None)
            continue
        if c.maxima is not None:  # 'predicted': the refined maxima of the complete grid, speculative ones dropped
            c.peaks = [c.refining[index] for index in c.maxima]
        result = FrfResult(points=c.points, peaks=sorted(c.peaks, key=lambda p: p.frequency_hz),
                           force_amplitude=c.job.force_amplitude)
        if c.job.supervisor and len(c.supervisor) == len(c.points):
            code = 0
            for _, cause, _ in c.supervisor.values():
                code |= cause
            result.supervisor_trips = [c.supervisor[i][2] for i in range(len(c.points))]
            result.supervisor_causes = tuple(name for bit, name in enumerate(_SUPERVISOR_CAUSES) if code >> bit & 1)
        results.append(result)
    return results


def default_segments(points: int, curves: int, slots: int = DEFAULT_SLOTS) -> int:
    """Returns how many segments a curve of ``points`` is split into when ``curves`` curves share ``slots``:
    enough to give every slot one, but at least 8 points each (a segment's first point starts from rest)."""
    return max(1, min(math.ceil(slots / max(1, curves)), points // 8))


# Fewer simulations than this in a batch and the per-step work in Python (about 0.1 ms for the whole
# batch) costs more than TwinPlant's loop; run_frf's 'auto' then keeps TwinPlant.
WORTHWHILE_SLOTS = 8
#: Most grid points of a real-damper curve's segment (each starts from rest) unless ``segments`` is given.
REAL_SEGMENT_POINTS = 5


def _with_completion(curve: _Curve, generator, tasks: deque, interior_maxima):
    """Runs a segment task; when the curve's last segment ends, queues the refinement of its peaks."""
    result = yield from generator
    curve.pending -= 1
    count = curve.job.refined_peaks
    if curve.pending == 0:
        ratio = np.array([p.amplitude_ratio for p in curve.points])
        maxima = interior_maxima(ratio, count)
        if curve.job.start == "predicted":
            curve.maxima = maxima
            for index in maxima:
                if index not in curve.refining:
                    _Rounds(curve, index, tasks)
        elif curve.job.damper == "mr":  # in rounds from the grid maximum's state (twin.engine.jobs)
            curve.maxima = maxima
            for index in maxima:
                _Rounds(curve, index, tasks, curve.snapshots[index])
        else:
            for index in maxima:
                tasks.appendleft((curve.job, _refinement(curve, index)))
    elif curve.job.start == "predicted" and count:
        # Points are still missing (queued, or running; often one that dwells to the cap): refine the maxima
        # the known points already show, away from the missing ones, instead of waiting for the whole grid,
        # once no missing point is predicted to rise above them (the points start from the highest predicted
        # down, so the peaks are known after the first wave and their rounds overlap the rest of the grid;
        # the margin covers the predictions' error for C1-C3, 1-4 %).
        # A refinement depends only on its grid point and bracket, so the result is the same; a maximum the
        # missing points change is refined once the grid is complete, and a speculative one that is not among
        # the final maxima is dropped.
        known = np.array([-math.inf if p is None else p.amplitude_ratio for p in curve.points])
        missing = np.flatnonzero(~np.isfinite(known))
        expected = float(np.max(curve.expected_ratio[missing])) if missing.size else -math.inf
        near_missing = set((missing[:, None] + np.arange(-1, 2)).ravel().tolist())
        candidates = [i for i in interior_maxima(np.nan_to_num(known, neginf=-1e300), len(known))
                      if i not in near_missing]
        candidates = sorted(candidates, key=lambda i: known[i], reverse=True)[:count]
        for index in candidates:
            if index not in curve.refining and known[index] >= (1 + _PREDICTION_MARGIN) * expected:
                _Rounds(curve, index, tasks)
    return result


def _progress_bars(curves):
    """One tqdm bar per curve, on stderr; tqdm disables them when stderr is not a terminal."""
    bars = []
    for position, curve in enumerate(curves):
        curve.bar = tqdm(total=len(curve.frequencies), desc=curve.label, position=position, leave=True,
                         disable=None, unit="pt", dynamic_ncols=True)
        bars.append(curve.bar)
    return bars
