"""The modal simplification as a plant: the 2-DOF modal model (:mod:`twin.plant.modal`) integrated exactly
over each control period (zero-order hold), closed around the same controller and damper objects as the
MuJoCo twin (:class:`twin.engine.simulation.TwinPlant`)."""

from __future__ import annotations

import copy
import math

import numpy as np

from controllers.measurements import Measurements
from twin.plant.end_stops import end_stop_force
from twin.plant.modal import modal_matrices, zero_order_hold_transition
from twin.plant.parameters import BridgeParameters, SimulationSettings, TmdParameters, require_finite
from twin.plant.record import Record, check_divergence, check_travel

__all__ = ["ModalPlant"]


class ModalPlant:
    """Time integration of the modal model under the same controller and damper objects as the twin.

    The interface (``reset``, ``run``, ``snapshot``, ``restore``) is that of
    :class:`twin.engine.simulation.TwinPlant`; the disturbing force is applied directly to the deck.
    """

    def __init__(self, bridge: BridgeParameters, tmd: TmdParameters, settings: SimulationSettings,
                 controller, damper, *, locked: bool = False, passive_damping: float = 0.0):
        self.bridge, self.tmd, self.settings = bridge, tmd, settings
        self.controller, self.damper, self.locked = controller, damper, locked
        self.mass, self.damping, self.stiffness = modal_matrices(
            bridge, tmd, passive_damping=passive_damping, locked=locked)
        self.ndof = self.mass.shape[0]
        if self.ndof == 2:
            tmd.check_stop_timestep(settings.control_period, "simulation.control_period")
        self.measurements = Measurements()
        self._discrete = {}
        self.reset()

    def reset(self) -> None:
        """Returns the model to rest with the excitation's phase at zero."""
        self.state = np.zeros(2 * self.ndof + 2)
        self.state[2 * self.ndof + 1] = 1.0  # (sin, cos) of the phase
        self.time = 0.0
        self.controller.reset()
        self.damper.reset()
        self.last_damper_force = 0.0

    def start_in_steady_state(self, frequency_hz: float, force_amplitude: float) -> bool:
        """Resets into the steady state predicted at ``frequency_hz`` (twin.plant.steady_start, exact here for the
        locked and passive cases), the controller seeded (C1-C3); returns False, at rest, where there is no
        prediction (a damper other than the ideal one, a controller without one)."""
        self.reset()
        from twin.plant.steady_start import plant_steady_start  # C1-C3's kernels: loaded where a run starts steady

        start = plant_steady_start(self, frequency_hz, force_amplitude)
        if start is None:
            return False
        if self.ndof == 2:
            self.state[:4] = start.deck.imag, start.stroke.imag, start.deck_velocity.imag, start.stroke_velocity.imag
        else:
            self.state[:2] = start.deck.imag, start.deck_velocity.imag
        return True

    def snapshot(self):
        """Returns a copy of the whole state (model, controller, damper) for :meth:`restore`."""
        return copy.deepcopy((self.state, self.time, self.controller, self.damper, self.last_damper_force))

    def restore(self, snapshot) -> None:
        """Restores a state taken by :meth:`snapshot`."""
        self.state, self.time, self.controller, self.damper, self.last_damper_force = copy.deepcopy(snapshot)

    def _transition(self, omega: float, force_amplitude: float):
        key = (omega, force_amplitude)
        if key not in self._discrete:
            self._discrete[key] = zero_order_hold_transition(self.mass, self.damping, self.stiffness, omega,
                                                             force_amplitude, self.settings.control_period)
        return self._discrete[key]

    def run(self, frequency_hz: float, force_amplitude: float, duration: float) -> Record:
        """Runs under Fw sin(phase) from the current state; returns the record at the control rate."""
        require_finite("frequency", frequency_hz, "Hz", minimum=0)
        require_finite("force_amplitude", force_amplitude, "N", minimum=0, strict_minimum=False)
        omega = 2 * math.pi * frequency_hz
        transition, force_input = self._transition(omega, force_amplitude)
        h = self.settings.control_period
        n_steps = int(round(duration / h))
        z = self.state
        n = self.ndof
        rec = Record(*(np.empty(n_steps) for _ in range(7)), stop_force=np.empty(n_steps))
        meas, controller, damper_force = self.measurements, self.controller, self.damper.force
        meas.excitation_frequency = omega
        f_act = self.last_damper_force
        t0 = self.time
        # The state's values as Python floats (the same doubles): the controller's and the damper's scalar
        # arithmetic is several times faster on them than on numpy scalars.
        time_log, x1_log, xd_log, vd_log, v1_log, f_log, fw_log, stop_log = (memoryview(a) for a in (
            rec.time, rec.deck_displacement, rec.stroke, rec.stroke_velocity, rec.deck_velocity, rec.damper_force,
            rec.disturbing_force, rec.stop_force))
        # The end stops (twin.plant.end_stops), their force held over the step as the damper's. Held from the step's
        # start over the exact flow, a stiff spring's force lags by half a step, which acts as a negative damping
        # k_s h / 2 (half the buffers' own at 1 ms); evaluated at the step's predicted mid-point x_d + xdot_d h / 2
        # the lag is of second order, as in MuJoCo's semi-implicit step, and the two agree (tests/test_end_stops.py).
        half_step = 0.5 * h
        travel, stop_stiffness, stop_damping = self.tmd.travel, self.tmd.stop_stiffness, self.tmd.stop_damping
        # z_k+1 = transition z_k + force_input (f_act + stop): the product by BLAS (ndarray.dot into a buffer, the
        # same dgemv as the @ operator), the sum on the Python floats (the same IEEE products and sums as numpy's
        # elementwise ones, so the same doubles), the state copied back into a buffer for the next product.
        z, product = np.array(z, dtype=float), np.empty_like(z, dtype=float)
        step_product, force_input_values = transition.dot, force_input.tolist()
        values = z.tolist()
        for k in range(n_steps):
            x1, v1 = values[0], values[n]
            xd, vd = (values[1], values[3]) if n == 2 else (0.0, 0.0)
            meas.time = t0 + k * h
            meas.deck_displacement, meas.stroke, meas.stroke_velocity, meas.damper_force = x1, xd, vd, f_act
            meas.deck_velocity = v1
            f_act = damper_force(controller(meas), xd, vd) if n == 2 else 0.0
            stop = end_stop_force(xd + half_step * vd, vd, travel, stop_stiffness, stop_damping) if n == 2 else 0.0
            time_log[k] = meas.time
            x1_log[k], xd_log[k], vd_log[k], v1_log[k] = x1, xd, vd, v1
            f_log[k] = f_act
            stop_log[k] = stop
            fw_log[k] = force_amplitude * values[2 * n]
            held = f_act + stop
            step_product(z, out=product)
            values = [a + b * held for a, b in zip(product.tolist(), force_input_values)]
            z[:] = values
        self.state, self.time, self.last_damper_force = z, t0 + n_steps * h, f_act
        check_divergence(rec.time, {"deck displacement x1": rec.deck_displacement, "stroke x_d": rec.stroke},
                         self.settings.divergence_limit, " (modal model)")
        check_travel(rec.time, rec.stroke, self.tmd, f" at {frequency_hz:g} Hz (modal model)")
        return rec
