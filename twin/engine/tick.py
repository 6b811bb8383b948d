"""The control tick of n simulations of the twin: sensors -> force law -> force tracking, supervisor, driver faults
-> damper -> rotor torque and shaker drive, compiled, written once for every engine.

Both engines step the twin's MuJoCo model with this chain between the position-velocity stages and the actuation
stage of each step (TwinPlant's ``mj_step1`` -> controller -> ``mj_step2``):

* the batch engine (twin.engine.batch) calls :func:`sense`, the estimators' samples
  (:meth:`controllers.vectorised.VectorisedController.estimate`) and :func:`actuate` over its n slots between two
  ``mujoco.batch`` steps;
* the compiled single run (twin.engine.compiled) calls the same three kernels for its one simulation (n = 1) from
  MuJoCo's control callback, inside one ``mj_step(nstep)``.

The order is the loop's (twin.engine.simulation.TwinPlant._advance, the Python path for what only Python can run:
a controller of one's own, energy, modal-mass schedules), and every value is computed by the device's own kernel
(twin.plant.sensors.sensors_tick, controllers.semi_active.force_law, controllers.groundhook.switching_force,
controllers.force_tracking.tracking_tick, controllers.supervisor.supervisor_tick, twin.plant.faults,
twin.plant.mr_damper.mr_damper_tick, twin.plant.dampers.ideal_damper_force, twin.plant.shaker), so the three paths
agree to the bit (tests/test_compiled_path.py, tests/test_batch*.py).

Arrays are per simulation (shape (n,) or (n, row) for a device's row of parameters or state), logs (length, n)
written at row ``row``. Boolean flags may be bool or integer arrays.
"""

from __future__ import annotations

from numba import njit

from controllers.force_tracking import tracking_tick
from controllers.groundhook import switching_force
from controllers.semi_active import force_law
from controllers.supervisor import PARAMETER_COLUMNS as SUPERVISOR_PARAMETERS
from controllers.supervisor import supervisor_tick
from twin.plant.dampers import ideal_damper_force
from twin.plant.faults import fault_command, fault_readings
from twin.plant.mr_damper import STATE_COLUMNS as DAMPER_STATE
from twin.plant.mr_damper import mr_damper_tick
from twin.plant.sensors import estimate_velocities, sensor_readings, sensors_tick
from twin.plant.shaker import amplifier_drive, harmonic_terms

__all__ = ["actuate", "sense"]

_LAST_FORCE = DAMPER_STATE.index("last_force")
_COIL_CURRENT = DAMPER_STATE.index("current")
_FALLBACK_CURRENT = SUPERVISOR_PARAMETERS.index("fallback_current")


@njit(cache=True, error_model="numpy", nogil=True)
def actuate(xd, vd, control_x, control_v, viscous, stiffness, friction, residual, force_limit, half_oil, torque_per_force,
            damper_column, phase, half_dphase, feed_forward, target_position, target_velocity, position_gain,
            velocity_gain, deck_q, arm_q, deck_v, arm_v, shaker_column, log_x1, log_xd, log_force, log_disturbing,
            log_velocity, row, real, tracking_rows, tracking_states, currents, coulomb_forces, measured_force,
            damper_rows, damper_states, log_desired, log_clipped, log_command, log_current, law, high, low, control_x1,
            control_v1, supervised, supervisor_rows, supervisor_states, restart, fault_counts, fault_tables,
            sim_time, harmonic, forward_terms, position_terms, velocity_terms, applied_force, tracking_feed_forward,
            tracking_demagnetising, supervisor_cause):  # pragma: no cover - compiled
    """One control tick of every simulation after its sensors (:func:`sense`) and estimators, compiled (numba, no
    fast-math), each value with the operations of the scalar devices in the same order:

    * the force law (1) of the controller's x_d, xdot_d (``control_x``, ``control_v``: the true ones, or the
      real damper's sensors), f_des = (c xdot_d + k x_d) + Fc sgn(xdot_d) (controllers.semi_active.force_law), or
      where ``law`` is not 0 the switching law controllers.groundhook.switching_force of the controller's x1,
      xdot_1 (``control_x1``, ``control_v1``: true, or the laser and its estimated derivative) and x_d, xdot_d;
    * the ideal damper (7)-(8) with its rated force ``force_limit`` (+inf: none), twin.plant.dampers.ideal_damper_force
      (IdealDamper.force);
      or, where ``real``, the force tracking (controllers.force_tracking.tracking_tick, with the load cell's
      ``measured_force``; its feed-forward current and demagnetising flag into ``tracking_feed_forward``,
      ``tracking_demagnetising``) and the MR damper (twin.plant.mr_damper.mr_damper_tick) at the true x_d, xdot_d;
      f_act into ``applied_force``; the torque -f L on the rotor, with the explicit half of a classical TMD's oil
      damper added (as TwinPlant);
    * where ``supervised``, the fail-safe supervisor (controllers.supervisor.supervisor_tick, as
      FailSafeSupervisor) between the force tracking and the driver, on the laser, LVDT and load cell readings
      (the cause code of the tick into ``supervisor_cause``); ``restart[i]`` is set where it asks for the law's restart (the engine resets the simulation's law after the
      tick, as the scalar supervisor calls the controller's reset); then the driver faults of ``fault_tables[i]``
      (twin.plant.faults.fault_command, as TwinPlant with a FaultSet);
    * the shaker's amplifier, twin.plant.shaker (as TwinPlant.run): feed-forward at mid-step plus the centring loop
      on the armature's absolute position and velocity; with ``harmonic`` the harmonic drive's terms from its
      ``phase`` (twin.plant.shaker.harmonic_terms), else any excitation's terms of this tick (``forward_terms``,
      ``position_terms``, ``velocity_terms``, as TwinPlant.run_excitation);
    * the logs of row ``row``: x1, x_d, f_act plus the oil damper's force (the force the MR-STMD receives), the
      force the deck receives and xdot_d; with the real damper f_des, f_clip, the current command and the coil
      current.
    """
    for i in range(xd.shape[0]):
        v = vd[i]
        x = xd[i]
        cv = control_v[i]
        if law[i] != 0:
            command = switching_force(law[i], high[i], low[i], control_x1[i], control_v1[i], control_x[i], cv)
        else:
            command = force_law(viscous[i], stiffness[i], friction[i], control_x[i], cv)
        if real[i]:
            current, clipped, feed_forward_current, demagnetising = tracking_tick(
                tracking_rows[i], tracking_states[i], currents, coulomb_forces, command, cv, measured_force[i])
            tracking_feed_forward[i] = feed_forward_current
            tracking_demagnetising[i] = demagnetising
            applied = current
            if supervised[i]:
                fallback, cause, restart_law = supervisor_tick(supervisor_rows[i], supervisor_states[i],
                                                               control_x1[i], control_x[i], measured_force[i], current)
                supervisor_cause[i] = cause
                if restart_law:
                    restart[i] = True
                if fallback:
                    applied = supervisor_rows[i, _FALLBACK_CURRENT]
            if fault_counts[i] > 0:
                applied = fault_command(fault_tables[i, :fault_counts[i]], sim_time[i], applied)
            force = mr_damper_tick(damper_rows[i], damper_states[i], applied, x, v)
            log_desired[row, i] = command
            log_clipped[row, i] = clipped
            log_command[row, i] = current
            log_current[row, i] = damper_states[i, _COIL_CURRENT]
        else:
            force = ideal_damper_force(command, v, residual[i], force_limit[i])
        applied_force[i] = force
        damper_column[i] = torque_per_force[i] * (force + half_oil[i] * v)
        if harmonic:
            forward, position_term, velocity_term = harmonic_terms(feed_forward[i], target_position[i],
                                                                   target_velocity[i], phase[i], half_dphase[i])
        else:
            forward, position_term, velocity_term = forward_terms[i], position_terms[i], velocity_terms[i]
        drive = amplifier_drive(forward, position_term, velocity_term, position_gain[i], velocity_gain[i], deck_q[i],
                                arm_q[i], deck_v[i], arm_v[i])
        shaker_column[i] = drive
        log_x1[row, i] = deck_q[i]
        log_xd[row, i] = x
        log_force[row, i] = force + (half_oil[i] + half_oil[i]) * v
        log_disturbing[row, i] = -drive
        log_velocity[row, i] = v


@njit(cache=True, error_model="numpy", nogil=True)
def sense(real, xd, vd, deck_q, acceleration, acceleration_part, fresh, sensor_rows, sensor_states, noise, noise_row,
          damper_states, control_x, control_v, measured_force, log_x1, log_acceleration, log_measured_force,
          row, deck_v, control_x1, control_v1, held_acceleration, fault_counts, fault_tables, fault_held, fault_noise,
          fault_noise_row, fault_bursts, fault_range, sim_time):  # pragma: no cover - compiled
    """The sensors of the real damper's simulations at one tick (twin.plant.sensors.sensors_tick, as TwinPlant with
    a SensorSuite): the laser, LVDT, load cell (the damper's force of the previous tick) and accelerometer
    (the shaker's acceleration of the previous step, ``acceleration`` + ``acceleration_part``: qacc of the deck
    and of the armature, or MuJoCo's sensor and 0; at the first tick after a reset or a restore (``fresh``)
    ``held_acceleration``: 0 after a reset, as MuJoCo's reset sensordata, the reading held at the snapshot after
    a restore, as TwinPlant.restore), the controller's x_d and xdot_d estimate into ``control_x``, ``control_v``,
    the load cell into ``measured_force``, the laser and the accelerometer into the logs (eq. 28), the laser's x1
    and its estimated xdot_1 into ``control_x1``, ``control_v1``; each draws row ``noise_row[i]`` of ``noise``. The
    other simulations' controllers see the true x_d, xdot_d, x1, xdot_1 (copied).

    A simulation with faults (``fault_counts[i]`` rows of ``fault_tables[i]``, twin.plant.faults) reads its sensors
    in the two halves of sensors_tick with twin.plant.faults.fault_readings between them, as SensorSuite.measure
    with a FaultSet: the readings, the faults (their held values ``fault_held[i]``; a noise burst's draws from the
    flat stream ``fault_noise`` of the FaultSet's seed, ``fault_counts[i]`` per tick from row
    ``fault_noise_row[i]``), then the velocity estimators."""
    for i in range(xd.shape[0]):
        if real[i]:
            a = held_acceleration[i] if fresh[i] else acceleration[i] + acceleration_part[i]
            fresh[i] = False
            k = fault_counts[i]
            if k == 0:
                x1, xm, vm, fm, am, v1m = sensors_tick(sensor_rows[i], sensor_states[i], noise, noise_row[i],
                                                       deck_q[i], xd[i], vd[i], damper_states[i, _LAST_FORCE], a)
            else:
                x1, xm, fm, am = sensor_readings(sensor_rows[i], noise, noise_row[i], deck_q[i], xd[i],
                                                 damper_states[i, _LAST_FORCE], a)
                first = fault_noise_row[i] * k if fault_bursts[i] else 0
                x1, xm, fm, am = fault_readings(fault_tables[i, :k], fault_held[i, :k], sim_time[i],
                                                fault_noise[first:first + k], fault_range[i], x1, xm, fm, am)
                if fault_bursts[i]:
                    fault_noise_row[i] += 1
                vm, v1m = estimate_velocities(sensor_rows[i], sensor_states[i], xm, x1)
            noise_row[i] += 1
            control_x[i] = xm
            control_v[i] = vm
            control_x1[i] = x1
            control_v1[i] = v1m
            measured_force[i] = fm
            log_x1[row, i] = x1
            log_acceleration[row, i] = am
            log_measured_force[row, i] = fm
        else:
            control_x[i] = xd[i]
            control_v[i] = vd[i]
            control_x1[i] = deck_q[i]
            control_v1[i] = deck_v[i]
