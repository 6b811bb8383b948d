"""The compiled block (twin.engine.compiled): TwinPlant's control chain as MuJoCo's C control callback, one
``mj_step(nstep)`` per run, gives the Python loop's trajectory and record to the bit.

Bit-identical is the expected result, not a tolerance choice: MuJoCo calls its control callback inside ``mj_step``
where the loop runs its chain (between ``mj_step1``'s stages and ``mj_step2``'s), and the callback, the batch
engine's tick (twin.engine.tick) at n = 1, does the loop's floating-point operations in the loop's order with the
same compiled kernels (the ideal damper, the amplifier, the estimators' samples, the switching laws, the sensors,
the force tracking, the MR damper) and the controller's own Python law update at a zero crossing.
"""

import mujoco
import numpy as np
import pytest

from controllers import PassiveViscous
from twin.engine import compiled, tick
from twin.engine.factory import fail_safe_supervisor, make_plant
from twin.engine.jobs import FrfJob
from twin.engine.measured import make_mr_plant
from twin.engine.simulation import TwinPlant
from twin.plant.dampers import IdealDamper
from twin.plant.excitation import Chirp
from twin.plant.faults import Fault, FaultSet
from twin.plant.laws import design_controller
from twin.plant.parameters import BRIDGE_PRESETS, BridgeParameters, ShakerParameters, SimulationSettings, TmdParameters
from twin.plant.record import SimulationError
from twin.plant.sensors import SensorParameters, SensorSuite


def _pair(job):
    """The same plant twice: on the loop and on the compiled block (TwinPlants; the real damper's MeasuredPlant
    around one)."""
    loop, fast = make_plant(job), make_plant(job)
    inner = (lambda plant: plant.plant) if job.damper == "mr" else (lambda plant: plant)
    inner(loop).compiled_path, inner(fast).compiled_path = False, True
    return loop, fast


def _state(plant):
    spec = mujoco.mjtState.mjSTATE_INTEGRATION
    state = np.empty(mujoco.mj_stateSize(plant.model, spec))
    mujoco.mj_getState(plant.model, plant.data, state, spec)
    return state


def _assert_same_run(loop_record, fast_record, loop, fast):
    for name, expected in vars(loop_record).items():
        if expected is None:
            assert getattr(fast_record, name) is None, name
        else:
            np.testing.assert_array_equal(getattr(fast_record, name), expected, err_msg=name)
    np.testing.assert_array_equal(_state(fast), _state(loop))
    assert fast.last_damper_force == loop.last_damper_force
    assert repr(fast.measurements) == repr(loop.measurements)  # the last tick's, as the controller saw them
    assert repr(getattr(_law(fast), "state", None)) == repr(getattr(_law(loop), "state", None))


def _law(plant):
    """The force law: the plant's controller, or the one inside the real damper's force tracking."""
    tracking = getattr(plant.controller, "controller", None)
    return tracking.force_law if tracking is not None else plant.controller


@pytest.mark.parametrize("job", [
    FrfJob(controller="passive"),  # the classical TMD: its oil damper, half of it applied by the tick
    FrfJob(controller="passive_emulated", damping_gain=0.7, residual_force=2.0),
    FrfJob(controller="C2", damping_gain=0.7, residual_force=2.0),
    FrfJob(controller="C3", damping_gain=0.7, residual_force=2.0, frequency_source="known"),
    FrfJob(controller="groundhook_velocity"),
    FrfJob(controller="none"),
], ids=["classical", "passive", "C2", "C3-known", "groundhook", "locked"])
def test_the_compiled_block_is_the_loop_bit_for_bit(job, counted_blocks):
    """A stepped sine (3.0 Hz then 3.05 Hz, continuing from the first run's state, the C2 law through several zero
    crossings), records, final states and controller states equal."""
    loop, fast = _pair(job)
    assert compiled.covers(fast)
    for frequency, duration in ((3.0, 2.0), (3.05, 1.0)):
        _assert_same_run(loop.run(frequency, 230.0, duration), fast.run(frequency, 230.0, duration), loop, fast)
    assert counted_blocks == [True, True]
    assert mujoco.get_mjcb_control() is None  # uninstalled after the block


@pytest.mark.parametrize("controller", ["C2", "passive"])
def test_the_real_damper_chain_runs_compiled_as_on_the_loop(controller, counted_blocks):
    """Sensors (with the seed's noise, across a block of draws), force tracking and the MR damper: the measured
    record (the sensors' readings, f_des, f_clip, the current command and the coil current) and every device's
    state equal, and the noise generator is where the loop leaves it."""
    loop, fast = _pair(FrfJob(controller=controller, damping_gain=0.7, residual_force=2.0, damper="mr"))
    assert compiled.covers(fast.plant)
    for frequency, duration in ((3.0, 4.5), (3.05, 1.0)):  # 5500 ticks: the sensors draw a second noise block
        _assert_same_run(loop.run(frequency, 230.0, duration), fast.run(frequency, 230.0, duration), loop.plant,
                         fast.plant)
    tracking = (loop.controller.controller, fast.controller.controller)
    assert fast.plant.sensors._index == loop.plant.sensors._index
    np.testing.assert_array_equal(fast.plant.sensors._noise, loop.plant.sensors._noise)
    np.testing.assert_array_equal(fast.plant.sensors.state, loop.plant.sensors.state)
    np.testing.assert_array_equal(tracking[1].state, tracking[0].state)
    assert [getattr(tracking[1], name) for name in compiled._TRACKING_OUTPUTS] == [
        getattr(tracking[0], name) for name in compiled._TRACKING_OUTPUTS]
    np.testing.assert_array_equal(fast.controller.damper.state, loop.controller.damper.state)
    assert fast.plant.sensors._rng.standard_normal() == loop.plant.sensors._rng.standard_normal()
    assert counted_blocks == [True, True]


def test_a_chirp_runs_compiled_as_on_the_loop(counted_blocks):
    job = FrfJob(controller="C2", damping_gain=0.7, residual_force=2.0)
    loop, fast = _pair(job)
    chirp = Chirp(2.8, 3.4, 2.0, 230.0)
    _assert_same_run(loop.run_excitation(chirp, 2.0), fast.run_excitation(chirp, 2.0), loop, fast)
    assert counted_blocks == [True]


def _assert_same_safety(loop, fast):
    """The supervisor's and the faults' Python side after the runs: events, restarts, trips, the stuck values and
    the noise bursts' generator."""
    if loop.supervisor is not None:
        assert fast.supervisor.events == loop.supervisor.events
        assert (fast.supervisor.restarts, fast.supervisor.fallback) == (loop.supervisor.restarts,
                                                                        loop.supervisor.fallback)
        np.testing.assert_array_equal(fast.supervisor.state, loop.supervisor.state)
    if loop.faults is not None:
        np.testing.assert_array_equal(fast.faults.held, loop.faults.held)
        assert fast.faults._index == loop.faults._index
        assert fast.faults._rng.standard_normal() == loop.faults._rng.standard_normal()


# Permanent faults of an FRF (as tests/test_faults_frf.py: the noise burst at the supervisor's threshold restarts
# the law many times a second) and faults that start and end inside the runs (a scenario's)
WINDOWED = (Fault("lvdt_dropout", 0.8, 1.3), Fault("noise_burst", 1.5, 2.5, noise_rms=1e-4),
            Fault("driver_stuck_2A", 2.7, 3.0), Fault("load_cell_failure", 3.05, 3.2, mode="stuck"),
            Fault("power_loss", 3.3, 3.4))


@pytest.mark.parametrize("faults, supervisor", [
    (("noise_burst:1e-4",), True), (("lvdt_stuck", "driver_stuck_0A"), True), (("driver_stuck_2A",), False),
    (("load_cell_failure:stuck",), False), ((), True), (WINDOWED, True), (WINDOWED, False)],
    ids=["noise-burst", "stuck-lvdt-and-driver", "driver-2A", "load-cell", "healthy-supervised", "windowed-supervised",
         "windowed"])
def test_the_supervisor_and_the_faults_run_compiled_as_on_the_loop(faults, supervisor, counted_blocks):
    """The real damper's chain with the fail-safe supervisor and faults of the readings and of the driver: records,
    device states, the supervisor's events, restarts and trips, the faults' stuck values and noise generator equal
    (C2 at 2.95 Hz for 2 s, then 3.0 Hz for 1.6 s from there)."""
    if faults and isinstance(faults[0], Fault):
        plants = []
        for path in (False, True):
            fault_set = FaultSet(faults, seed=0)
            guard = fail_safe_supervisor(TmdParameters(), BRIDGE_PRESETS["nominal"], SensorParameters(), 1e-3) \
                if supervisor else None
            law = design_controller("C2", damping_gain=0.7, design_bridge=BRIDGE_PRESETS["nominal"],
                                    tmd=TmdParameters(), residual_force=2.0, control_period=1e-3,
                                    frequency_source="zero_crossings")
            plant = make_mr_plant(BRIDGE_PRESETS["nominal"], TmdParameters(), ShakerParameters(), SimulationSettings(),
                                  law, faults=fault_set, supervisor=guard)
            plant.plant.compiled_path = path
            plants.append(plant)
        loop, fast = plants
    else:
        loop, fast = _pair(FrfJob(controller="C2", damping_gain=0.7, residual_force=2.0, damper="mr",
                                  faults=faults, supervisor=supervisor))
    assert compiled.covers(fast.plant)
    for frequency, duration in ((2.95, 2.0), (3.0, 1.6)):
        _assert_same_run(loop.run(frequency, 230.0, duration), fast.run(frequency, 230.0, duration), loop.plant,
                         fast.plant)
        _assert_same_safety(loop.plant, fast.plant)
    if supervisor and faults:
        assert loop.plant.supervisor.trips >= 1  # the supervisor acted
    if faults and faults[0] == "noise_burst:1e-4":
        assert loop.plant.supervisor.restarts > 1
    assert counted_blocks == [True, True]


class _OwnViscous:
    """A user's own controller in Python: f_des = c xdot_d, as PassiveViscous."""

    def __init__(self, damping):
        self.damping = damping

    def reset(self):
        pass

    def __call__(self, measurements):
        return self.damping * measurements.stroke_velocity


def _plant(controller, bridge=None, **settings):
    plant = TwinPlant(bridge or BRIDGE_PRESETS["nominal"], TmdParameters(), ShakerParameters(),
                      SimulationSettings(**settings), controller, IdealDamper(2.0))
    plant.compiled_path = True
    return plant


def test_a_python_controller_runs_on_the_loop_with_the_same_physics(counted_blocks):
    """Not covered, so the loop runs it; the viscous law it computes is PassiveViscous's, run compiled."""
    own, builtin = _plant(_OwnViscous(80.0)), _plant(PassiveViscous(80.0))
    assert not compiled.covers(own) and compiled.covers(builtin)
    _assert_same_run(own.run(3.0, 230.0, 2.0), builtin.run(3.0, 230.0, 2.0), own, builtin)
    assert counted_blocks == [True]  # only the built-in law's run


@pytest.mark.parametrize("settings", [{"integrator": "RK4"}, {"control_period": 2e-3}], ids=["RK4", "sub-stepped"])
def test_what_the_block_does_not_cover_runs_on_the_loop(settings):
    """Under RK4 MuJoCo calls the callback at its four stages (the loop takes each step with mj_step); a control
    period of several steps holds the command."""
    assert not compiled.covers(_plant(PassiveViscous(80.0), **settings))


@pytest.mark.parametrize("law", ["passive", "C2"])
def test_a_warning_of_mujoco_is_reported_as_by_the_loop(law, tmp_path, monkeypatch, counted_blocks):
    """A numerically unstable model (it warns at t = 3 ms): the block is run again on the loop from the state before
    it (the law's estimators put back), so the error names the same step and counts and the states after it are the loop's; the
    callback is uninstalled and models compile afterwards."""
    monkeypatch.chdir(tmp_path)
    stiff = BridgeParameters("stiff", 1681.0, 1e15, 0.004)
    messages, plants = [], []
    for path in (False, True):
        controller = PassiveViscous(80.0) if law == "passive" else design_controller(
            "C2", damping_gain=0.7, design_bridge=BRIDGE_PRESETS["nominal"], tmd=TmdParameters(), residual_force=2.0,
            control_period=1e-3, frequency_source="zero_crossings")
        plant = _plant(controller, bridge=stiff)
        plant.compiled_path = path
        with pytest.raises(SimulationError) as error:
            plant.run(3.0, 100.0, 2.0)
        messages.append(str(error.value))
        plants.append(plant)
    assert messages[1] == messages[0] and "mjWARN_BADQACC" in messages[0]
    np.testing.assert_array_equal(_state(plants[1]), _state(plants[0]))
    assert repr(getattr(plants[1].controller, "state", None)) == repr(getattr(plants[0].controller, "state", None))
    assert counted_blocks == [False]
    assert mujoco.get_mjcb_control() is None
    _plant(PassiveViscous(80.0))  # a model compiles


def test_a_warning_with_the_real_damper_is_reported_as_by_the_loop(tmp_path, monkeypatch, counted_blocks):
    """As above with the sensors, force tracking and MR damper: their states (the noise generator's too) are put
    back before the loop runs the block again."""
    monkeypatch.chdir(tmp_path)
    stiff = BridgeParameters("stiff", 1681.0, 1e15, 0.004)
    messages, plants = [], []
    for path in (False, True):
        plant = make_mr_plant(stiff, TmdParameters(), ShakerParameters(), SimulationSettings(), PassiveViscous(80.0))
        plant.plant.compiled_path = path
        with pytest.raises(SimulationError) as error:
            plant.run(3.0, 100.0, 2.0)
        messages.append(str(error.value))
        plants.append(plant)
    assert messages[1] == messages[0] and "mjWARN_BADQACC" in messages[0]
    loop, fast = (p.plant for p in plants)
    np.testing.assert_array_equal(fast.sensors.state, loop.sensors.state)
    np.testing.assert_array_equal(fast.controller.damper.state, loop.controller.damper.state)
    np.testing.assert_array_equal(fast.controller.controller.state, loop.controller.controller.state)
    assert fast.sensors._index == loop.sensors._index
    assert fast.sensors._rng.standard_normal() == loop.sensors._rng.standard_normal()
    assert counted_blocks == [False]


def test_the_callback_loads_once_per_process():
    first = compiled.compile_time()
    assert compiled.compile_time() == first and first > 0


def test_the_sensor_log_keeps_ticks_and_blocks_in_order():
    """SensorSuite.take_log with a tick of the loop, then a compiled block's rows, then a tick: the rows in order."""
    sensors = SensorSuite()
    sensors.start_log()
    columns = len(SensorSuite._LOG_NAMES)
    sensors.log.append(tuple(range(columns)))
    sensors.log.append(np.arange(columns, 3 * columns, dtype=float).reshape(2, columns))
    sensors.log.append(tuple(range(3 * columns, 4 * columns)))
    log = sensors.take_log()
    np.testing.assert_array_equal(log["time"], [0.0, columns, 2 * columns, 3 * columns])
    np.testing.assert_array_equal(log["measured_shaker_acceleration"], [columns - 1, 2 * columns - 1,
                                                                        3 * columns - 1, 4 * columns - 1])


def test_a_run_shorter_than_the_blocks_minimum_runs_on_the_loop(counted_blocks):
    """Below MINIMUM_STEPS the block's setup costs more than it saves; the short runs continue the same
    trajectory as one run would."""
    loop, fast = _pair(FrfJob(controller="passive"))
    steps = compiled.MINIMUM_STEPS - 1
    h = fast.model.opt.timestep
    short = [fast.run(3.0, 230.0, steps * h) for _ in range(3)]
    assert not any(counted_blocks)
    whole = loop.run(3.0, 230.0, 3 * steps * h)
    np.testing.assert_array_equal(np.concatenate([r.stroke for r in short]), whole.stroke)


def test_a_model_compiles_while_the_c_callback_is_installed_and_it_ignores_other_data():
    """Unlike a Python callback (while one is installed by mujoco.set_mjcb_control, every compile fails), the C callback leaves compiles working; a compile and another
    simulation's steps call it, and it does nothing for them (no tick counted, their ctrl untouched)."""
    callback, table = compiled._compiled_callback()
    other = _plant(PassiveViscous(80.0))
    table[tick.STEP] = 0
    mujoco.set_mjcb_control(callback.ctypes)
    try:
        built = _plant(PassiveViscous(80.0))  # compiles the twin's model
        mujoco.mj_step(other.model, other.data, nstep=10)
    finally:
        mujoco.set_mjcb_control(None)
    assert built.model.nu == other.model.nu
    assert table[tick.STEP] == 0 and not other.data.ctrl.any()


# Under-damped (0.1 c2) under 2 kN at 3 Hz the classical-law MR-STMD hits its end stops within a second
# (tests/test_end_stops.py integrates it independently).
IN_CONTACT = FrfJob(controller="passive_emulated", damping_gain=0.1, force_amplitude=2000.0)


def test_the_end_stops_push_the_mass_back_on_the_block_as_on_the_loop(counted_blocks):
    """The stops' force enters the rotor torque with its sign: the block is the loop to the bit in contact, and each
    contact is a buffer's: no deeper than the entry speed v0 lets a spring-dashpot of the stops' k_s, c_s alone take
    the mass (the damped oscillator's first peak v0 / omega_s exp(-zeta atan(sqrt(1 - zeta^2) / zeta) / sqrt(1 -
    zeta^2)): the springs and the damper resist as well), and over before half its damped period (pi / omega_d)."""
    loop, fast = _pair(IN_CONTACT)
    rec = fast.run(3.0, 2000.0, 2.0)
    _assert_same_run(loop.run(3.0, 2000.0, 2.0), rec, loop, fast)
    assert counted_blocks == [True]
    tmd, h = fast.tmd, fast.model.opt.timestep
    omega, zeta = tmd.stop_frequency, tmd.stop_damping_ratio
    root = np.sqrt(1 - zeta ** 2)
    first_peak = np.exp(-zeta * np.arctan(root / zeta) / root) / omega
    beyond = np.abs(rec.stroke) > tmd.travel
    starts = np.flatnonzero(beyond[1:] & ~beyond[:-1]) + 1
    ends = np.flatnonzero(beyond[:-1] & ~beyond[1:]) + 1
    assert len(starts) >= 4 and len(ends) == len(starts)  # every contact over before the run's end
    for start, end in zip(starts, ends):
        depth = np.max(np.abs(rec.stroke[start:end])) - tmd.travel
        assert 0 < depth <= first_peak * abs(rec.stroke_velocity[start - 1]), start
        assert (end - start) * h <= np.pi / (omega * root), start
        # the buffer pushes only, away from its end of the travel
        assert np.all(rec.stop_force[start:end] * np.sign(rec.stroke[start:end]) >= 0), start


def test_a_broken_spring_takes_its_share_of_k2_on_the_block_as_on_the_loop(counted_blocks):
    """broken_spring from t = 0 (a quarter of k2) through the compiled tick: the loop's bits, and the trajectory of
    the same device built with 0.75 k2 (MuJoCo's own spring: no fault in the path), as tests/test_faults.py finds
    for the loop."""
    from dataclasses import replace

    broken = FrfJob(controller="passive", damper="mr", faults=("broken_spring",), supervisor=False)
    loop, fast = _pair(broken)
    rec = fast.plant.run(2.9, 230.0, 2.0)
    _assert_same_run(loop.plant.run(2.9, 230.0, 2.0), rec, loop.plant, fast.plant)
    weaker = make_plant(replace(broken, faults=(), tmd=replace(broken.tmd, spring_stiffness=0.75 * broken.tmd.spring_stiffness)))
    weaker.plant.compiled_path = True
    reference = weaker.plant.run(2.9, 230.0, 2.0)
    assert counted_blocks == [True, True]
    scale = np.max(np.abs(reference.stroke))
    np.testing.assert_allclose(rec.stroke, reference.stroke, rtol=0, atol=1e-9 * scale)


def test_the_force_tracking_reads_its_whole_bingham_table_on_the_block(counted_blocks):
    """Three times the optimal damping at 600 N asks for currents up to the table's 2 A: the inverse Bingham model's
    interpolation between its highest points (1.0, 1.5 and 2.0 A) on the block as on the loop."""
    loop, fast = _pair(FrfJob(controller="passive", damper="mr", damping_gain=3.0, supervisor=False))
    rec = fast.run(3.0, 600.0, 1.5)
    _assert_same_run(loop.run(3.0, 600.0, 1.5), rec, loop.plant, fast.plant)
    assert counted_blocks == [True]
    high = rec.current_command[(rec.current_command > 1.0) & (rec.current_command < 2.0)]
    assert len(high) > 10
