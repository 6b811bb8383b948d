"""The clipped-optimal law: an LQR force from a Kalman filter's state, clipped by the damper (Dyke et al. 1996).

Source: Dyke S J, Spencer B F Jr, Sain M K and Carlson J D 1996, "Modeling and control of magnetorheological
dampers for seismic response reduction", Smart Mater. Struct. 5 565-575 (its control algorithm: a linear
optimal controller computes the desired force f_c from the measured responses and the measured damper force;
the damper's command voltage is switched between 0 and its maximum, v = V_max H((f_c - f) f)). Here the optimal
controller is the discrete LQR of the bridge + TMD model and the responses are estimated by a steady-state
Kalman filter (the LQG structure of Dyke's H2/LQG design, with this set-up's sensors).

**The model and the twin's signs.** The design bridge's mode (modal mass m1, stiffness k1, damping ratio zeta1
at the anti-node, deck displacement x1) carries the MR-STMD (moving mass m2, springs k2, stroke
x_d = x2 - x1 relative to the deck, no viscous damper of its own). The damper force f acts +f on the deck and
-f on the mass, so a dissipative force has f xdot_d > 0; the disturbing force Fw acts on the deck. In the
coordinates q = [x1, x_d] (the project's modal model, twin.plant.modal.modal_matrices, massless rotor)

    M q'' + C q' + K q = [Fw, -f],   M = [[m1 + m2, m2], [m2, m2]],   C = diag(c1, 0),   K = diag(k1, k2),

with c1 = 2 zeta1 m1 omega1. With the state x = [x1, x_d, xdot_1, xdot_d] and a force held over each control
period h (zero-order hold, as every engine holds the damper force between ticks), the exact discretisation is

    x_{k+1} = A x_k + B_f f_k + B_w w_k,   [[A, B_f, B_w], [0, I, 0], [0, 0, I]] = expm([[A_c, b_f, b_w], 0] h),

A_c = [[0, I], [-M^-1 K, -M^-1 C]], b_f = [0; M^-1 [0, -1]], b_w = [0; M^-1 [1, 0]]: a positive f accelerates
the deck by f / m1 and the stroke by -(1 / m1 + 1 / m2) f.

**The desired force (LQR).** f_c,k = -K x_hat_k minimises the sum over the ticks of

    J = sum_k [ (k1 x1_k^2 + m1 xdot1_k^2) / (k1 X_r^2) + (f_k / F_r)^2 ],

twice the deck's mechanical energy (kinetic plus potential; k1 X^2 for a free oscillation of amplitude X at
omega1) against the damper force relative to the rated force F_r (TmdParameters.rated_force,
40 N for the prototype). ``reference_deck_amplitude`` X_r is the deck amplitude whose energy weighs as much as
the rated force: a smaller X_r asks for more force. The stroke is not weighted: the TMD is there to move. K =
(R + B_f^T S B_f)^-1 B_f^T S A with S the stabilising solution of the discrete algebraic Riccati equation
(scipy.linalg.solve_discrete_are), Q = diag(k1, 0, m1, 0) / (k1 X_r^2), R = 1 / F_r^2. The sampled cost is
the continuous one's sum at the ticks (not its exact discretisation, which differs by terms of relative order
omega h, 0.02 at 3 Hz and 1 kHz).

**The state estimate (steady-state Kalman filter).** At tick k the law reads the laser's x1 and the LVDT's
x_d (y_k = C x_k + v_k, C selects x1 and x_d), the load cell's force of the previous tick f_{k-1}
(signals[DAMPER_FORCE], the force that was held over the last period) and the shaker's accelerometer a_k
(signals[SHAKER_ACCELERATION]), from which the disturbing force is Fw_k = -ms a_k (ms the shaking mass).
Each tick:

    predict:  x_pred = A x_hat_{k-1} + B_f f_{k-1} + B_w w,   w = (Fw_{k-1} + Fw_k) / 2
    update:   x_hat_k = x_pred + L (y_k - C x_pred)

(the mean of the two samples is the force held over the period to second order in h; the first measured
sample alone where the previous one was not). The process noise is an unknown force on the deck, white from
tick to tick with the rms sigma_w (entering like w), plus the load cell's noise on the known damper force
(DesignContext.force_noise, entering like f); the measurement noise is the laser's and the LVDT's
(DesignContext.deck_noise, stroke_noise), at least ``measurement_noise_floor`` (the ideal damper's signals are
exact, 0: a filter designed for no noise would invert the measurement and amplify every rounding; the floor
keeps its bandwidth finite). L = P C^T (C P C^T + R_v)^-1 with P the a-priori covariance, the stabilising
solution of the filter's Riccati equation (the dual one, solve_discrete_are(A^T, (R_v^-1/2 C)^T, Q_w, I) with
the measurements whitened). Two gains are designed:

* disturbance measured (ms > 0 and the accelerometer's reading finite): sigma_w^2 = ``model_error_force``^2 +
  (ms sigma_a)^2, what the model does not know (the actual bridge is not the design bridge; the
  accelerometer's noise sigma_a, DesignContext.acceleration_noise);
* disturbance not measured (ms = 0, or the reading is NaN: the engines' ideal-damper paths have no
  accelerometer): w = 0 and sigma_w^2 = ``model_error_force``^2 + ``disturbance_force``^2: the disturbance
  itself becomes unknown process noise.

**The command.** The law returns f_c = -K x_hat_k unclipped. With the ideal damper the engine clips it (7)-(8):
the damper gives f_c where f_c xdot_d > 0, else the residual force F0 with the sign of xdot_d. With the real MR
damper the law declares the on/off current rule of Dyke et al. (controllers.force_tracking, mode 'on_off'):
i = i_max H((f_c - f_m) f_m), f_m the load cell's force, instead of the paper's force tracking.

**The defaults** (:data:`CLIPPED_OPTIMAL_PARAMETERS`), as multiples of the rated force F_r so that they carry to
a full-scale device (whose disturbing force the twin scales with its rated force, so its response with F_r/k1):

* ``reference_deck_amplitude`` X_r = 25 F_r / k1 (1.52 mm on the nominal bridge: F_r = 40 N, k1 = 656.5 kN/m).
  Chosen on the modal 2-DOF of the nominal bridge with the ideal damper limited to the rated force (F0 = 0),
  the twin's Fw = 230 N (twin.plant.parameters.DEFAULT_FORCE_AMPLITUDE, the force at which C2 asks for about the
  rated force), the disturbance measured, 2.6-3.8 Hz in 0.05 Hz steps of 8 s each: the peak X1 k1 / Fw was
  12.09, 9.34, 8.00, 7.64, 7.49, 7.69, 7.85 for X_r = 0.25, 0.5, 0.98, 1.22, 1.52, 1.83, 2.0 mm; the default is
  the lowest. Without the limit it then asks for at most 43.8 N (about the rated force) and gives 7.39; the
  passive Den Hartog TMD (1.0 c2) gives 10.47 on that grid.
* ``model_error_force`` = F_r: the deck force the model may miss (the actual bridge is not the design bridge).
  With the twin's sensors (twin.plant.sensors.SensorParameters) on a passive TMD at f1 under 230 N, the rms
  errors of x_hat in x1 and xdot_1 are below 0.06 % and 0.12 % of their rms values on the design bridge, 1.6 %
  and 7.6 % on the project's lighter bridge (f1 + 10.9 %; 7.0 % and 15 % with 10 N, a filter that trusts the
  design bridge more). A larger value lets more of the sensors' noise into x_hat.
* ``disturbance_force`` = 4 F_r (160 N for the prototype, the rms of a 226 N harmonic: the twin's Fw = 230 N).
* ``measurement_noise_floor`` = 1 um, a fifth of the laser's 5 um: with exact signals (the ideal damper) and the
  disturbance not measured, the filter's fastest error poles are then at about 42 Hz, well inside the 500 Hz
  Nyquist band of the 1 kHz tick.

**Limits.** The law is designed for the design bridge and does not adapt to its frequency (C1-C3 do): on the
project's lighter and heavier bridges (modal 2-DOF, Fw = 230 N, the rated force limit, the sensors) its peak X1
k1 / Fw was 33 and 49, above the passive TMD's 22.5 and 36.5. The stroke is not weighted: at Fw = 230 N it
reaches 27 mm with the ideal damper limited to the rated force, 32 mm through the real MR damper's chain
(twin.engine.measured.make_mr_plant with tracking={'mode': 'on_off'}), beyond the LVDT's +-25 mm.

The kernels (controllers.kernels) hold the gains in the law's parameter row (:data:`LAW_PARAMETERS`) and the
estimate in its state row (:data:`LAW_STATE`); the design is done once in Python with scipy's Riccati solvers.
Nothing here imports the simulator.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numba import carray, njit
from scipy.linalg import expm, solve_discrete_are

from controllers.kernels import (DAMPER_FORCE, DECK_DISPLACEMENT, SHAKER_ACCELERATION, STROKE, KernelLaw, LawKernel,
                                 command_kernel, sample_kernel)
from controllers.registry import DesignContext, ParameterError
from controllers.builtin_laws import (CLIPPED_OPTIMAL_PARAMETERS, DISTURBANCE_RATIO, MODEL_ERROR_RATIO,
                                     REFERENCE_AMPLITUDE_RATIO)

__all__ = ["ClippedOptimalDesign", "ClippedOptimalController", "design_clipped_optimal", "modal_model",
           "LAW_PARAMETERS", "LAW_STATE", "CLIPPED_OPTIMAL_PARAMETERS", "REFERENCE_AMPLITUDE_RATIO",
           "MODEL_ERROR_RATIO", "DISTURBANCE_RATIO"]

_N = 4  # the state [x1, x_d, xdot_1, xdot_d]
_M = 2  # the measurements [x1, x_d]

#: The law's parameter row, in this order: the LQR gain K (4), the transition A (4 x 4, row after row), the
#: damper force's input B_f (4), the disturbance's input B_w (4), the filter's gain with the disturbance measured
#: (4 x 2, row after row) and without it (4 x 2), and the shaking mass ms [kg].
LAW_PARAMETERS = (("feedback_gain", _N), ("transition", _N * _N), ("force_input", _N), ("disturbance_input", _N),
                  ("measured_filter_gain", _N * _M), ("unmeasured_filter_gain", _N * _M), ("shaking_mass", 1))
_K = 0
_A = _K + _N
_BF = _A + _N * _N
_BW = _BF + _N
_LM = _BW + _N
_LU = _LM + _N * _M
_MS = _LU + _N * _M
_PARAMETER_SIZE = _MS + 1
#: The law's state row: the estimate x_hat = [x1, x_d, xdot_1, xdot_d] [m, m, m/s, m/s], the previous tick's
#: disturbing force Fw [N] and whether it was measured (1) or not (0).
LAW_STATE = ("deck_displacement", "stroke", "deck_velocity", "stroke_velocity", "previous_disturbance",
             "previous_measured")
_PREVIOUS_FW, _PREVIOUS_MEASURED = _N, _N + 1
_STATE_SIZE = len(LAW_STATE)


@njit(inline="always")
def _predicted(p, row, x0, x1, x2, x3, force, disturbance):  # pragma: no cover - compiled
    """Row ``row`` of A x + B_f f + B_w w."""
    a = _A + _N * row
    return (p[a] * x0 + p[a + 1] * x1 + p[a + 2] * x2 + p[a + 3] * x3 + p[_BF + row] * force
            + p[_BW + row] * disturbance)


@sample_kernel
def clipped_optimal_sample(parameters, state, signals):  # pragma: no cover - compiled
    """The Kalman filter's predict and update (module docstring) from this tick's signals; returns 0 (no event)."""
    p = carray(parameters, (_PARAMETER_SIZE,))
    s = carray(state, (_STATE_SIZE,))
    shaking_mass = p[_MS]
    acceleration = signals[SHAKER_ACCELERATION]
    measured = shaking_mass > 0.0 and math.isfinite(acceleration)
    if measured:
        disturbance = -shaking_mass * acceleration
        held = 0.5 * (s[_PREVIOUS_FW] + disturbance) if s[_PREVIOUS_MEASURED] != 0.0 else disturbance
        gain = _LM
    else:
        disturbance = 0.0
        held = 0.0
        gain = _LU
    force = signals[DAMPER_FORCE]
    if not math.isfinite(force):
        force = 0.0
    x0, x1, x2, x3 = s[0], s[1], s[2], s[3]
    e0 = _predicted(p, 0, x0, x1, x2, x3, force, held)
    e1 = _predicted(p, 1, x0, x1, x2, x3, force, held)
    e2 = _predicted(p, 2, x0, x1, x2, x3, force, held)
    e3 = _predicted(p, 3, x0, x1, x2, x3, force, held)
    deck, stroke = signals[DECK_DISPLACEMENT], signals[STROKE]
    r0 = deck - e0 if math.isfinite(deck) else 0.0
    r1 = stroke - e1 if math.isfinite(stroke) else 0.0
    s[0] = e0 + p[gain] * r0 + p[gain + 1] * r1
    s[1] = e1 + p[gain + 2] * r0 + p[gain + 3] * r1
    s[2] = e2 + p[gain + 4] * r0 + p[gain + 5] * r1
    s[3] = e3 + p[gain + 6] * r0 + p[gain + 7] * r1
    s[_PREVIOUS_FW] = disturbance
    s[_PREVIOUS_MEASURED] = 1.0 if measured else 0.0
    return 0


@command_kernel
def clipped_optimal_command(parameters, state, signals):  # pragma: no cover - compiled
    """The desired force f_c = -K x_hat [N], unclipped."""
    return -(parameters[_K] * state[0] + parameters[_K + 1] * state[1] + parameters[_K + 2] * state[2]
             + parameters[_K + 3] * state[3])


# -- the design -----------------------------------------------------------------------------------------------------

def modal_model(context: DesignContext) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Returns (M, C, K) of the design bridge with the MR-STMD in q = [x1, x_d] (module docstring)."""
    m1, k1, m2, k2 = context.modal_mass, context.primary_stiffness, context.tmd_mass, context.spring_stiffness
    c1 = 2.0 * context.bridge_damping_ratio * m1 * context.bridge_angular_frequency
    return (np.array([[m1 + m2, m2], [m2, m2]]), np.array([[c1, 0.0], [0.0, 0.0]]), np.array([[k1, 0.0], [0.0, k2]]))


@dataclass(frozen=True)
class ClippedOptimalDesign:
    """The designed clipped-optimal law (module docstring), SI units, state x = [x1, x_d, xdot_1, xdot_d].

    Attributes:
      transition, force_input, disturbance_input: A (4 x 4), B_f (4), B_w (4) of the zero-order-hold model.
      state_weight, force_weight: the LQR's Q (4 x 4) [1/m^2 and s^2/m^2 scaled] and R [1/N^2].
      feedback_gain: K (4): f_c = -K x_hat [N/m, N/m, N s/m, N s/m].
      measurement_covariance: R_v (2 x 2) [m^2].
      measured_process_covariance, unmeasured_process_covariance: Q_w (4 x 4) with and without the measured
        disturbance.
      measured_filter_gain, unmeasured_filter_gain: L (4 x 2) of each case.
      shaking_mass: ms [kg] (0: the disturbance is never measured).
      control_period: h [s].
    """

    transition: np.ndarray
    force_input: np.ndarray
    disturbance_input: np.ndarray
    state_weight: np.ndarray
    force_weight: float
    feedback_gain: np.ndarray
    measurement_covariance: np.ndarray
    measured_process_covariance: np.ndarray
    unmeasured_process_covariance: np.ndarray
    measured_filter_gain: np.ndarray
    unmeasured_filter_gain: np.ndarray
    shaking_mass: float
    control_period: float

    def parameter_row(self) -> np.ndarray:
        """Returns the law's parameter row (:data:`LAW_PARAMETERS`)."""
        return np.concatenate([self.feedback_gain, self.transition.ravel(), self.force_input, self.disturbance_input,
                               self.measured_filter_gain.ravel(), self.unmeasured_filter_gain.ravel(),
                               [self.shaking_mass]]).astype(float)


def _require(name: str, value: float, unit: str, *, strict: bool = True) -> float:
    """Returns ``value`` if finite and > 0 (>= 0 where not ``strict``), else raises ParameterError in one line."""
    number = isinstance(value, (int, float)) and not isinstance(value, bool) and math.isfinite(value)
    if not (number and (value > 0.0 if strict else value >= 0.0)):
        unit_text = f" {unit}" if unit else ""
        raise ParameterError(f"context.{name} = {value!r}{unit_text} is out of range; allowed: finite and "
                             f"{'>' if strict else '>='} 0{unit_text}")
    return float(value)


def _filter_gain(transition: np.ndarray, process: np.ndarray, measurement: np.ndarray) -> np.ndarray:
    """The steady-state Kalman gain L = P C^T (C P C^T + R_v)^-1, P the a-priori covariance.

    The measurements are whitened (divided by their rms noise, so R_v becomes I) before the Riccati solver: in SI
    units (covariances of order 1e-12 m^2) its QZ reordering is badly scaled, and its solution's relative residual
    was 1e-9 to 1e-8 against 1e-14 to 1e-12 whitened (tests/test_clipped_optimal.py iterates the equation).
    """
    output = np.zeros((_M, _N))
    output[0, 0] = output[1, 1] = 1.0
    whitening = np.diag(1.0 / np.sqrt(np.diag(measurement)))
    covariance = solve_discrete_are(transition.T, (whitening @ output).T, process, np.eye(_M))
    return covariance @ output.T @ np.linalg.inv(output @ covariance @ output.T + measurement)


def design_clipped_optimal(context: DesignContext, *, reference_deck_amplitude: float, model_error_force: float,
                           disturbance_force: float, measurement_noise_floor: float) -> ClippedOptimalDesign:
    """Designs the law for ``context`` (module docstring): the model, the LQR gain and the two filter gains.

    The keyword arguments are the law's parameters (:data:`CLIPPED_OPTIMAL_PARAMETERS`), checked here too;
    a value or a number of ``context`` out of range raises ParameterError in one line naming it.
    """
    given = dict(reference_deck_amplitude=reference_deck_amplitude, model_error_force=model_error_force,
                 disturbance_force=disturbance_force, measurement_noise_floor=measurement_noise_floor)
    for parameter in CLIPPED_OPTIMAL_PARAMETERS:
        given[parameter.name] = parameter.check(given[parameter.name])
    reference_deck_amplitude, model_error_force, disturbance_force, measurement_noise_floor = (
        given[p.name] for p in CLIPPED_OPTIMAL_PARAMETERS)
    for name, unit in (("primary_stiffness", "N/m"), ("modal_mass", "kg"), ("bridge_angular_frequency", "rad/s"),
                       ("tmd_mass", "kg"), ("spring_stiffness", "N/m"), ("control_period", "s"),
                       ("rated_force", "N")):
        _require(name, getattr(context, name), unit)
    for name, unit in (("bridge_damping_ratio", ""), ("shaking_mass", "kg"), ("deck_noise", "m"),
                       ("stroke_noise", "m"), ("force_noise", "N"), ("acceleration_noise", "m/s^2")):
        _require(name, getattr(context, name), unit, strict=False)
    h = context.control_period
    mass, damping, stiffness = modal_model(context)
    inverse_mass = np.linalg.inv(mass)
    augmented = np.zeros((_N + 2, _N + 2))
    augmented[:2, 2:4] = np.eye(2)
    augmented[2:4, :2] = -inverse_mass @ stiffness
    augmented[2:4, 2:4] = -inverse_mass @ damping
    augmented[2:4, 4] = inverse_mass @ np.array([0.0, -1.0])  # the damper force: -f on the stroke coordinate
    augmented[2:4, 5] = inverse_mass @ np.array([1.0, 0.0])  # a force on the deck
    exact = expm(augmented * h)
    transition, force_input, disturbance_input = exact[:_N, :_N], exact[:_N, 4], exact[:_N, 5]

    k1, m1, rated = context.primary_stiffness, context.modal_mass, context.rated_force
    state_weight = np.diag([k1, 0.0, m1, 0.0]) / (k1 * reference_deck_amplitude ** 2)
    force_weight = 1.0 / rated ** 2
    riccati = solve_discrete_are(transition, force_input[:, None], state_weight, np.array([[force_weight]]))
    b = force_input[:, None]
    feedback_gain = np.linalg.solve(force_weight + b.T @ riccati @ b, b.T @ riccati @ transition)[0]

    deck_noise = max(context.deck_noise, measurement_noise_floor)
    stroke_noise = max(context.stroke_noise, measurement_noise_floor)
    measurement = np.diag([deck_noise ** 2, stroke_noise ** 2])
    force_noise = np.outer(force_input, force_input) * context.force_noise ** 2
    deck_force = np.outer(disturbance_input, disturbance_input)
    known = model_error_force ** 2 + (context.shaking_mass * context.acceleration_noise) ** 2
    unknown = model_error_force ** 2 + disturbance_force ** 2
    measured_process = deck_force * known + force_noise
    unmeasured_process = deck_force * unknown + force_noise
    return ClippedOptimalDesign(
        transition=transition, force_input=force_input, disturbance_input=disturbance_input,
        state_weight=state_weight, force_weight=force_weight, feedback_gain=feedback_gain,
        measurement_covariance=measurement, measured_process_covariance=measured_process,
        unmeasured_process_covariance=unmeasured_process,
        measured_filter_gain=_filter_gain(transition, measured_process, measurement),
        unmeasured_filter_gain=_filter_gain(transition, unmeasured_process, measurement),
        shaking_mass=float(context.shaking_mass), control_period=h)


class ClippedOptimalController(KernelLaw):
    """The clipped-optimal law (module docstring): ``law(measurements) -> f_c`` [N] by its compiled kernels.

    Args:
      design: a :class:`ClippedOptimalDesign` (:func:`design_clipped_optimal`).
    """

    name = "clipped_optimal"
    tracking = "on_off"  # with the real MR damper: Dyke et al.'s on/off current rule (controllers.force_tracking)
    kernel = LawKernel(clipped_optimal_command, clipped_optimal_sample)

    def __init__(self, design: ClippedOptimalDesign):
        self.design = design
        self.parameter_row = design.parameter_row()
        self.state_row = np.zeros(_STATE_SIZE)
        super().__init__()

    def reset(self) -> None:
        """Zeroes the estimate (the bridge at rest) and the remembered disturbance."""
        super().reset()
        self.state_row[:] = 0.0

    @property
    def estimate(self) -> np.ndarray:
        """A copy of x_hat = [x1, x_d, xdot_1, xdot_d] [m, m, m/s, m/s] after the last tick."""
        return self.state_row[:_N].copy()

    def __repr__(self) -> str:
        k = self.design.feedback_gain
        return (f"ClippedOptimalController(K = [{k[0]:.4g} N/m, {k[1]:.4g} N/m, {k[2]:.4g} N s/m, "
                f"{k[3]:.4g} N s/m], ms = {self.design.shaking_mass:g} kg)")


# -- the design of the registry's entry (controllers.builtin_laws) -------------------------------------------------

def design_law(context: DesignContext, **values) -> ClippedOptimalController:
    """The registry's 'clipped_optimal': the controller of :func:`design_clipped_optimal`."""
    return ClippedOptimalController(design_clipped_optimal(context, **values))
