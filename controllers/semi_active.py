"""The semi-active control laws C1, C2 and C3 of Weber & Maslanka (2014) (docs/model.md §2 and §4).

All three ask the MR damper for the stiffness + friction force of eq. (1),

    f_des = k x_d + Fc sgn(xdot_d),

with the frequency-adaptive targets of eqs. (2)-(6): the desired stiffness k_des retunes the
MR-STMD to the estimated frequency omega_w of the bridge, the desired friction Fc_des dissipates
per cycle what the Den Hartog viscous damper c_des would at the stroke amplitude X_d. They differ
in what they put into (1):

* **C1** (no correction): k = k_des of (2)-(3), Fc = Fc_des of (4)-(6).
* **C2** (precise stiffness): k = k*_des of (22), so that the equivalent stiffness (17) of the
  clipped force (7) with the residual force F0 (8) equals k_des; Fc = Fc_des.
* **C3** (precise damping): k = k_des, Fc = Fc*_des of (26), so that the equivalent damping (18)
  of the constrained force equals c_des.

Where no constraint is active (F0 <= Fc_des - |k_des| X_d, the band around omega1 where the
friction dominates) (22) and (26) return k_des and Fc_des exactly, so C1 = C2 = C3 there.

The controllers run at every control tick (1 kHz) inside a Python loop. The force law is
recomputed only when an input changes: at each confirmed zero crossing of x_d (a new half cycle,
hence a new X_d, and the filtered omega_w sampled at that instant), and, with
``frequency_source='known'``, when the known excitation frequency changes. Between those events
a call costs two estimator updates, one multiplication and one addition. Changing k at a zero
crossing of x_d also means the stiffness part k x_d does not jump.

The controllers return the desired force f_des [N]; clipping (7) and the residual force (8) are the
damper model's job (``twin.plant.dampers.IdealDamper``). Nothing here imports the simulator or mujoco.
"""

from __future__ import annotations

import math

import numpy as np
from numba import carray

from controllers.estimators import (AMPLITUDE_PARAMETERS, AMPLITUDE_STATE, FREQUENCY_PARAMETERS, FREQUENCY_STATE,
                                   HalfCycleAmplitudeEstimator, ZeroCrossingFrequencyEstimator, amplitude_sample,
                                   frequency_sample)
from controllers.force_law import force_law
from controllers.kernels import STROKE, STROKE_VELOCITY, KernelLaw, LawKernel, command_kernel, sample_kernel
from controllers.measurements import Measurements
from controllers.builtin_laws import CORRECTIONS, FREQUENCY_SOURCES

__all__ = [
    "CORRECTIONS",
    "FREQUENCY_SOURCES",
    "SemiActiveController",
    "c1",
    "c2",
    "c3",
    "force_law",
]


_QUARTER_PI = 0.25 * math.pi




# The rows of C1-C3 in their kernel form (controllers.kernels): the parameters are the applied k [N/m] and Fc [N]
# (the law's Python side recomputes them at each event), whether omega_w is estimated from the zero crossings
# (1) or known (0), and the two estimators' parameter rows; the state is the estimators' state rows.
LAW_PARAMETERS = ("applied_stiffness", "applied_friction", "estimating")
_K, _FC, _ESTIMATING = range(len(LAW_PARAMETERS))
_FREQUENCY_PARAMETERS = len(LAW_PARAMETERS)
_AMPLITUDE_PARAMETERS = _FREQUENCY_PARAMETERS + len(FREQUENCY_PARAMETERS)
_PARAMETER_SIZE = _AMPLITUDE_PARAMETERS + len(AMPLITUDE_PARAMETERS)
_AMPLITUDE_STATE = len(FREQUENCY_STATE)
_STATE_SIZE = _AMPLITUDE_STATE + len(AMPLITUDE_STATE)


@sample_kernel
def semi_active_sample(parameters, state, signals):  # pragma: no cover - compiled
    """One sample of x_d into the estimators (omega_w from the zero crossings where it is estimated, X_d always);
    returns 1 when the sample ended a half cycle: the law's event (SemiActiveController.on_event)."""
    p = carray(parameters, (_PARAMETER_SIZE,))
    s = carray(state, (_STATE_SIZE,))
    x = signals[STROKE]
    if p[_ESTIMATING] != 0.0:
        frequency_sample(s[:_AMPLITUDE_STATE], p[_FREQUENCY_PARAMETERS:_AMPLITUDE_PARAMETERS], x)
    return 1 if amplitude_sample(s[_AMPLITUDE_STATE:], p[_AMPLITUDE_PARAMETERS:], x) else 0


@command_kernel
def semi_active_command(parameters, state, signals):  # pragma: no cover - compiled
    """The force law (1) with the applied k and Fc: f_des = k x_d + Fc sgn(xdot_d)."""
    return force_law(0.0, parameters[_K], parameters[_FC], signals[STROKE], signals[STROKE_VELOCITY])


# ---------------------------------------------------------------------------------------------
# Scalar closed forms (the float-only counterparts of controllers.closed_forms, ~20x faster)
# ---------------------------------------------------------------------------------------------


def _desired_stiffness(k1: float, mu: float, omega_w: float, omega1: float, k2: float) -> float:
    """k_des = k1 mu_w / (mu_w + 1)^2 - k2 with mu_w = mu (omega_w / omega1)^2, eqs. (2)-(3)."""
    ratio = omega_w / omega1
    mu_w = mu * ratio * ratio
    return k1 * mu_w / ((mu_w + 1.0) * (mu_w + 1.0)) - k2


def _desired_damping(beta: float, m2: float, mu: float, omega_w: float, omega1: float) -> float:
    """c_des = beta 2 zeta2_w m2 omega_w, zeta2_w = sqrt(3 mu_w / (8 (mu_w + 1)^3)), eqs. (5)-(6)."""
    ratio = omega_w / omega1
    mu_w = mu * ratio * ratio
    zeta_w = math.sqrt(3.0 * mu_w / (8.0 * (1.0 + mu_w) ** 3))
    return beta * 2.0 * zeta_w * m2 * omega_w


def _corrected_stiffness(k: float, fc: float, amplitude: float, f0: float) -> float:
    """k*_des of (22) for k = k_des, Fc = Fc_des, X = X_d > 0, F0 >= 0 (no guard)."""
    d = fc - f0
    reach = abs(k) * amplitude
    if reach <= d:
        return k
    gap = d - reach
    discriminant = gap * gap + (d * d if d > 0.0 else -d * d if d < 0.0 else 0.0)
    root = math.sqrt(discriminant) if discriminant > 0.0 else 0.0
    magnitude = (root - gap) / amplitude
    return magnitude if k > 0.0 else -magnitude if k < 0.0 else 0.0


def _corrected_friction(fc: float, k: float, amplitude: float, f0: float, omega: float,
                        c_des: float) -> float:
    """Fc*_des of (26) for Fc = Fc_des, k = k_des, X = X_d, F0, omega_d = omega_w and c_des."""
    reach = abs(k) * amplitude
    if fc >= f0 + reach:
        return fc
    lowest = f0 - reach
    if fc < f0:
        return lowest
    argument = reach * (math.pi * omega * amplitude * c_des - 4.0 * f0)
    return lowest + math.sqrt(argument) if argument > 0.0 else lowest


# ---------------------------------------------------------------------------------------------
# Parameter checks
# ---------------------------------------------------------------------------------------------


def _number(name: str, value, allowed: str, unit: str, *, minimum: float = 0.0, strict: bool = False,
            maximum: float = math.inf, strict_maximum: bool = False, finite: bool = True) -> float:
    """Returns ``value`` as a float inside the stated range, or raises ValueError naming it."""
    unit_text = f" {unit}" if unit else ""
    try:
        number = float(value)
    except (TypeError, ValueError):
        raise ValueError(f"{name} = {value!r} is not a number; allowed: {allowed}{unit_text}") from None
    bad = (math.isnan(number) or (finite and math.isinf(number))
           or number < minimum or (strict and number == minimum)
           or number > maximum or (strict_maximum and number == maximum))
    if bad:
        raise ValueError(f"{name} = {value!r}{unit_text} is out of range; allowed: {allowed}{unit_text}")
    return number


def _choice(name: str, value, allowed) -> str:
    if value not in allowed:
        options = ", ".join(repr(option) for option in allowed)
        raise ValueError(f"{name} = {value!r} is unknown; allowed: {options}")
    return value


# ---------------------------------------------------------------------------------------------
# The controller
# ---------------------------------------------------------------------------------------------


class SemiActiveController(KernelLaw):
    """Frequency-adaptive stiffness + friction control of the MR-STMD: C1, C2 or C3 (docs/model.md §2, §4).

    Every tick the controller updates its estimators with the stroke x_d and returns

        f_des = k_applied x_d + Fc_applied sgn(xdot_d)        (1)

    * C1 (``correction='none'``): k_applied = k_des (2)-(3), Fc_applied = Fc_des (4)-(6);
    * C2 (``correction='stiffness'``): k_applied = k*_des of (22) (precise stiffness), guarded;
    * C3 (``correction='damping'``): Fc_applied = Fc*_des of (26) (precise damping).

    k_des and c_des use the estimated (or known) angular frequency omega_w; Fc_des and the
    corrections use X_d, the stroke amplitude of the last completed half cycle
    (:class:`~controllers.estimators.HalfCycleAmplitudeEstimator`, floored at
    ``minimum_amplitude``); (22) and (26) use the residual force ``residual_force`` the controller
    assumes for the damper, and (26) uses omega_d = omega_w.

    **Guard** (docs/model.md §8). (22) is unbounded as X_d -> 0 while F0 > Fc_des (|k*| ~ 2 (F0 - Fc_des) / X_d)
    and, for negative k_des, can ask for k* < -k2, i.e. a negative net stiffness of the MR-STMD
    while the stiffness force acts: the mass then latches at an offset, x_d stops crossing zero and
    the held law can pump energy. The controller therefore

    1. clamps the stiffness it applies (every law, though only C2's k* ever reaches the bounds in
       practice) so that the net stiffness of the MR-STMD stays inside
       ``minimum_net_stiffness_ratio * k2 <= k2 + k_applied <= maximum_net_stiffness_ratio * k2``
       (defaults 0.1 and 3.0: k_applied in [-0.9 k2, +2 k2] = [-8969, +19932] N/m for the
       prototype). The lower bound keeps a restoring spring (10 % of k2, an MR-STMD frequency of
       at least sqrt(0.1) = 32 % of its passive 3.10 Hz) under every applied force, so the mass
       cannot latch at an offset through a negative stiffness (a residual force larger than the
       inertial drive m2 x1'' can still lock it to the deck, as any Coulomb friction can, and no
       guard changes that); the upper bound caps the stiffness force a stale, small X_d can ask for
       when the amplitude then grows (at the bound, 2 k2 times a 15 mm stroke is 300 N, already
       seven times the damper's 40 N). With F0 = 2 N and damping_gain 0.7 on the nominal bridge,
       neither bound is reached from 2.6 to 3.8 Hz for strokes X_d >= 1 mm (the tightest case,
       2.6 Hz at X_d = 1 mm, asks for a net 10.1 % of k2), so the guard changes nothing there.
       Where it does act, (22) itself asks for latching: e.g. 2.6 Hz with F0/Fw = 2 % (X_d about
       0.5 mm) needs a net -21 % of k2, and without the guard that run diverges;
    2. applies the uncorrected C1 law (k_des and Fc_des, still clamped) until
       ``startup_half_cycles`` half cycles of x_d have been completed since the last reset, so that
       X_d comes from a whole half cycle and, with zero crossings, the frequency estimator has a
       first full period (three crossings);
    3. floors X_d at ``minimum_amplitude`` (the amplitude estimator does this), so no 1/X_d term
       divides by zero; until the first half cycle X_d = ``initial_amplitude``.

    Parameters
    ----------
    correction : {'none', 'stiffness', 'damping'}
        The control law: C1, C2 (eq. 22) or C3 (eq. 26); sets :attr:`name` to 'C1', 'C2' or 'C3'.
    damping_gain : float
        beta of (5) [-], >= 0 (1 = Den Hartog damping; the paper uses 1, 0.7 and 0.5).
    primary_stiffness : float
        k1, modal stiffness of the bridge [N/m], > 0 (656.48e3 for the Empa span).
    nominal_mass_ratio : float
        mu = m2 / m1 of the nominal bridge [-], > 0 (0.01566).
    bridge_angular_frequency : float
        omega1, the nominal first angular frequency [rad/s], > 0 (2 pi 3.145).
    tmd_mass : float
        m2 [kg], > 0 (26.325).
    spring_stiffness : float
        k2, the passive springs of the MR-STMD [N/m], > 0 (9966).
    residual_force : float, optional
        F0 [N], >= 0: the 0 A force the controller assumes in (22) and (26) (default 0; the
        prototype's is 2 N, up to 5 N with remanent magnetisation). With F0 = 0, C2 and C3 still
        correct for the clipping (7) where it constrains (|k_des| X_d > Fc_des).
    sample_period : float, optional
        Control period [s], > 0 (default 1e-3, the paper's 1 kHz).
    frequency_source : {'zero_crossings', 'known'}, optional
        Where omega_w comes from: the zero crossings of x_d, low-pass filtered (the paper's way,
        default), or ``measurements.excitation_frequency`` [rad/s] as given (stepped-sine FRFs,
        fast tests).
    filter_time_constant : float, optional
        Time constant [s] of the first-order filter on the zero-crossing frequency, >= 0
        (default 5, the paper's "about 5 s delay"; 0: unfiltered).
    initial_frequency : float, optional
        omega_w [rad/s] before the first estimate (the filter's initial state), > 0; default
        ``bridge_angular_frequency`` (then k_des = 0 at start-up).
    initial_amplitude : float, optional
        X_d [m] before the first completed half cycle, >= 0 (default 1e-3).
    minimum_amplitude : float, optional
        Floor of X_d [m], > 0 (default 1e-4 = 0.1 mm).
    hysteresis : float, optional
        Half-width [m] of the zero-crossing band of both estimators, >= 0 (default 1e-4); choose it
        above the stroke sensor's noise.
    amplitude_method : {'peak', 'integral'}, optional
        How X_d is measured over a half cycle (see the estimator; default 'peak').
    minimum_net_stiffness_ratio : float, optional
        Lower guard: k2 + k_applied >= this * k2; 0 <= value < 1 (default 0.1).
    maximum_net_stiffness_ratio : float, optional
        Upper guard: k2 + k_applied <= this * k2; > 1, ``math.inf`` disables it (default 3.0).
    startup_half_cycles : int, optional
        Completed half cycles before C2/C3 correct, >= 0 (default 4).

    Attributes
    ----------
    name : str
        'C1', 'C2' or 'C3'.
    frequency_estimator : ZeroCrossingFrequencyEstimator or None
        The omega_w estimator (None with ``frequency_source='known'``).
    amplitude_estimator : HalfCycleAmplitudeEstimator
        The X_d estimator.
    """

    __slots__ = (
        # parameters
        "name", "correction", "damping_gain", "primary_stiffness", "nominal_mass_ratio",
        "bridge_angular_frequency", "tmd_mass", "spring_stiffness", "residual_force", "sample_period",
        "frequency_source", "filter_time_constant", "initial_frequency", "initial_amplitude",
        "minimum_amplitude", "hysteresis", "amplitude_method", "minimum_net_stiffness_ratio",
        "maximum_net_stiffness_ratio", "startup_half_cycles", "frequency_estimator",
        "amplitude_estimator",
        # derived constants
        "_known", "_correct_stiffness", "_correct_friction", "_lowest_stiffness", "_highest_stiffness",
        # state
        "_half_cycles", "_corrections_on", "_omega", "_amplitude", "_k_des", "_c_des", "_fc_des",
        "_k_star", "_k", "_fc",
    )

    def __init__(self, *, correction: str = "none", damping_gain: float, primary_stiffness: float,
                 nominal_mass_ratio: float, bridge_angular_frequency: float, tmd_mass: float,
                 spring_stiffness: float, residual_force: float = 0.0, sample_period: float = 1e-3,
                 frequency_source: str = "zero_crossings", filter_time_constant: float = 5.0,
                 initial_frequency: float | None = None, initial_amplitude: float = 1e-3,
                 minimum_amplitude: float = 1e-4, hysteresis: float = 1e-4, amplitude_method: str = "peak",
                 minimum_net_stiffness_ratio: float = 0.1, maximum_net_stiffness_ratio: float = 3.0,
                 startup_half_cycles: int = 4):
        self.correction = _choice("correction", correction, tuple(CORRECTIONS))
        self.name = CORRECTIONS[correction]
        positive = "finite and > 0"
        self.damping_gain = _number("damping_gain", damping_gain, "finite and >= 0", "")
        self.primary_stiffness = _number("primary_stiffness", primary_stiffness, positive, "N/m", strict=True)
        self.nominal_mass_ratio = _number("nominal_mass_ratio", nominal_mass_ratio, positive, "", strict=True)
        self.bridge_angular_frequency = _number("bridge_angular_frequency", bridge_angular_frequency, positive,
                                                "rad/s", strict=True)
        self.tmd_mass = _number("tmd_mass", tmd_mass, positive, "kg", strict=True)
        self.spring_stiffness = _number("spring_stiffness", spring_stiffness, positive, "N/m", strict=True)
        self.residual_force = _number("residual_force", residual_force, "finite and >= 0", "N")
        self.sample_period = _number("sample_period", sample_period, positive, "s", strict=True)
        self.frequency_source = _choice("frequency_source", frequency_source, FREQUENCY_SOURCES)
        self.filter_time_constant = _number("filter_time_constant", filter_time_constant, "finite and >= 0", "s")
        if initial_frequency is None:
            initial_frequency = self.bridge_angular_frequency
        self.initial_frequency = _number("initial_frequency", initial_frequency, positive, "rad/s", strict=True)
        self.initial_amplitude = _number("initial_amplitude", initial_amplitude, "finite and >= 0", "m")
        self.minimum_amplitude = _number("minimum_amplitude", minimum_amplitude, positive, "m", strict=True)
        self.hysteresis = _number("hysteresis", hysteresis, "finite and >= 0", "m")
        self.amplitude_method = _choice("amplitude_method", amplitude_method, ("peak", "integral"))
        self.minimum_net_stiffness_ratio = _number(
            "minimum_net_stiffness_ratio", minimum_net_stiffness_ratio, ">= 0 and < 1", "",
            maximum=1.0, strict_maximum=True)
        self.maximum_net_stiffness_ratio = _number(
            "maximum_net_stiffness_ratio", maximum_net_stiffness_ratio, "> 1 (inf disables the bound)", "",
            minimum=1.0, strict=True, finite=False)
        if isinstance(startup_half_cycles, bool) or not isinstance(startup_half_cycles, int) \
                or startup_half_cycles < 0:
            raise ValueError(f"startup_half_cycles = {startup_half_cycles!r} is out of range; "
                             "allowed: an integer >= 0")
        self.startup_half_cycles = startup_half_cycles

        k2 = self.spring_stiffness
        self._lowest_stiffness = (self.minimum_net_stiffness_ratio - 1.0) * k2
        self._highest_stiffness = (self.maximum_net_stiffness_ratio - 1.0) * k2
        self._correct_stiffness = correction == "stiffness"
        self._correct_friction = correction == "damping"
        self._known = self.frequency_source == "known"
        if self._known:
            self.frequency_estimator = None
        else:
            self.frequency_estimator = ZeroCrossingFrequencyEstimator(
                self.sample_period, self.initial_frequency, self.filter_time_constant, self.hysteresis)
        self.amplitude_estimator = HalfCycleAmplitudeEstimator(
            self.initial_amplitude, self.minimum_amplitude, self.hysteresis, self.amplitude_method)
        self.parameter_row = np.zeros(_PARAMETER_SIZE)
        self.state_row = np.zeros(_STATE_SIZE)
        self.parameter_row[_ESTIMATING] = 0.0 if self.frequency_estimator is None else 1.0
        self._view_rows()
        super().__init__()
        self.reset()

    kernel = LawKernel(semi_active_command, semi_active_sample)

    def _view_rows(self) -> None:
        """Gives the estimators views of the law's rows (their parameters and state live there)."""
        frequency, amplitude = self.frequency_estimator, self.amplitude_estimator
        p, s = self.parameter_row, self.state_row
        if frequency is not None:
            p[_FREQUENCY_PARAMETERS:_AMPLITUDE_PARAMETERS] = frequency.parameters
            s[:_AMPLITUDE_STATE] = frequency.state
            frequency.parameters, frequency.state = p[_FREQUENCY_PARAMETERS:_AMPLITUDE_PARAMETERS], s[:_AMPLITUDE_STATE]
        p[_AMPLITUDE_PARAMETERS:_PARAMETER_SIZE] = amplitude.parameters
        s[_AMPLITUDE_STATE:_STATE_SIZE] = amplitude.state
        amplitude.parameters = p[_AMPLITUDE_PARAMETERS:_PARAMETER_SIZE]
        amplitude.state = s[_AMPLITUDE_STATE:_STATE_SIZE]

    def bind(self, parameter_row, state_row) -> None:
        """Moves the law's rows (and its estimators' views) into an engine's rows (KernelLaw.bind)."""
        super().bind(parameter_row, state_row)
        self._view_rows()

    def __setstate__(self, state) -> None:
        """A copy or an unpickled law: its estimators view its own rows again."""
        attributes, slots = state if isinstance(state, tuple) else (state, {})
        self.__dict__.update(attributes or {})
        for name, value in (slots or {}).items():
            setattr(self, name, value)
        self._view_rows()

    def prepare(self, angular_frequency) -> None:
        """With ``frequency_source='known'``: takes the excitation's omega [rad/s] before a run, as the first
        call would (the law recomputed where it changed)."""
        if self._known and angular_frequency != self._omega:
            self._set_known_frequency(angular_frequency)

    def on_event(self) -> None:
        """A half cycle ended in the sample kernel: the law takes the estimators' X_d (and omega_w)."""
        self._new_half_cycle()

    # -- the control loop ------------------------------------------------------------------------

    def reset(self) -> None:
        """Returns to the state after construction: estimators at their initial values, C1 law."""
        if self.frequency_estimator is not None:
            self.frequency_estimator.reset()
        self.amplitude_estimator.reset()
        self._half_cycles = 0
        self._corrections_on = self.startup_half_cycles == 0
        self._omega = self.initial_frequency
        self._amplitude = self.amplitude_estimator.amplitude
        self._update_law()

    def seed_steady_state(self, angular_frequency: float, stroke_amplitude: float) -> None:
        """Resets into the state after a long harmonic stroke x_d = X_d sin(omega t): omega_w (and its
        filter) at ``angular_frequency`` [rad/s], X_d at ``stroke_amplitude`` [m], the start-up half cycles
        over (C2/C3 correct), the law recomputed. Used to start an FRF point from its predicted steady
        state (twin.plant.steady_start); the crossing times are unknown until the next crossings."""
        self.reset()
        if self.frequency_estimator is not None:
            self.frequency_estimator.seed(angular_frequency)
        self.amplitude_estimator.seed(stroke_amplitude, self.startup_half_cycles)
        self.apply_estimates(float(angular_frequency), self.amplitude_estimator.amplitude, self.startup_half_cycles)

    def __call__(self, measurements: Measurements) -> float:
        """Updates the estimators with one sample and returns the desired force f_des of (1) [N].

        Raises
        ------
        ValueError
            With ``frequency_source='known'``, if ``measurements.excitation_frequency`` is None,
            not finite or not > 0 (checked only when it changes).
        """
        x = measurements.stroke
        if self._known:
            omega = measurements.excitation_frequency
            if omega != self._omega:
                self._set_known_frequency(omega)
        else:
            estimator = self.frequency_estimator
            frequency_sample(estimator.state, estimator.parameters, x)
        estimator = self.amplitude_estimator
        if amplitude_sample(estimator.state, estimator.parameters, x):  # a half cycle ended: new X_d (and omega_w)
            self._new_half_cycle()
        return force_law(0.0, self._k, self._fc, x, measurements.stroke_velocity)

    def _set_known_frequency(self, omega) -> None:
        if omega is None:
            raise ValueError("frequency_source = 'known' needs measurements.excitation_frequency [rad/s]; "
                             "got None")
        self._omega = _number("measurements.excitation_frequency", omega, "finite and > 0", "rad/s",
                              strict=True)
        self._update_law()

    def _new_half_cycle(self) -> None:
        """A zero crossing of x_d was confirmed: take the new X_d (and omega_w) and recompute."""
        estimator = self.amplitude_estimator
        omega = self._omega if self.frequency_estimator is None else self.frequency_estimator.angular_frequency
        self.apply_estimates(omega, estimator.amplitude, estimator.half_cycles)

    def apply_estimates(self, angular_frequency: float, stroke_amplitude: float, half_cycles: int) -> None:
        """Takes omega_w [rad/s], X_d [m] and the count of completed half cycles from the estimators and
        recomputes the law (2)-(6), (22)/(26) and the guard, as at a confirmed zero crossing.

        The controller's own estimators call this; :class:`controllers.vectorised.VectorisedController`
        runs the same estimators over many simulations at once and calls it for each one whose law changes.
        """
        self._half_cycles = half_cycles
        self._amplitude = stroke_amplitude
        self._omega = angular_frequency
        if half_cycles >= self.startup_half_cycles:
            self._corrections_on = True
        self._update_law()

    def _update_law(self) -> None:
        """Recomputes k_des, c_des, Fc_des (2)-(6), the correction (22) or (26) and the guard."""
        omega, amplitude, f0 = self._omega, self._amplitude, self.residual_force
        k_des = _desired_stiffness(self.primary_stiffness, self.nominal_mass_ratio, omega,
                                   self.bridge_angular_frequency, self.spring_stiffness)
        c_des = _desired_damping(self.damping_gain, self.tmd_mass, self.nominal_mass_ratio, omega,
                                 self.bridge_angular_frequency)
        fc_des = _QUARTER_PI * c_des * omega * amplitude
        k_star = k_des
        fc = fc_des
        if self._corrections_on:
            if self._correct_stiffness:
                k_star = _corrected_stiffness(k_des, fc_des, amplitude, f0)
            elif self._correct_friction:
                fc = _corrected_friction(fc_des, k_des, amplitude, f0, omega, c_des)
        self._k_des, self._c_des, self._fc_des, self._k_star, self._fc = k_des, c_des, fc_des, k_star, fc
        self._k = min(max(k_star, self._lowest_stiffness), self._highest_stiffness)
        self.parameter_row[_K] = self._k
        self.parameter_row[_FC] = fc

    # -- what figures and logs can show -------------------------------------------------------------

    @property
    def estimated_frequency(self) -> float:
        """omega_w [rad/s] the current law uses (the filtered estimate sampled at the last crossing)."""
        return self._omega

    @property
    def stroke_amplitude(self) -> float:
        """X_d [m] the current law uses (last completed half cycle, floored)."""
        return self._amplitude

    @property
    def desired_stiffness(self) -> float:
        """k_des of (2)-(3) at the estimated frequency [N/m]."""
        return self._k_des

    @property
    def corrected_stiffness(self) -> float:
        """k*_des of (22) before the guard [N/m] (C2 after start-up; k_des otherwise)."""
        return self._k_star

    @property
    def applied_stiffness(self) -> float:
        """The stiffness k in (1) [N/m]: the guarded k*_des (C2) or k_des (C1, C3)."""
        return self._k

    @property
    def desired_damping(self) -> float:
        """c_des of (5)-(6) [N s/m]."""
        return self._c_des

    @property
    def desired_friction(self) -> float:
        """Fc_des of (4) [N]."""
        return self._fc_des

    @property
    def applied_friction(self) -> float:
        """The friction amplitude Fc in (1) [N]: Fc*_des of (26) (C3) or Fc_des (C1, C2); can be < 0."""
        return self._fc

    @property
    def guard_active(self) -> bool:
        """Whether the net-stiffness clamp changes the stiffness the law asks for."""
        return self._k != self._k_star

    @property
    def corrections_active(self) -> bool:
        """Whether the start-up phase is over (C2/C3 apply their correction)."""
        return self._corrections_on

    @property
    def stiffness_bounds(self) -> tuple[float, float]:
        """(lowest, highest) applied stiffness the guard allows [N/m]."""
        return self._lowest_stiffness, self._highest_stiffness

    @property
    def state(self) -> dict:
        """A snapshot of the law's current values (SI units), for logging and figures."""
        return {
            "estimated_frequency": self._omega,
            "stroke_amplitude": self._amplitude,
            "desired_stiffness": self._k_des,
            "corrected_stiffness": self._k_star,
            "applied_stiffness": self._k,
            "desired_damping": self._c_des,
            "desired_friction": self._fc_des,
            "applied_friction": self._fc,
            "guard_active": self.guard_active,
            "corrections_active": self._corrections_on,
            "half_cycles": self._half_cycles,
        }

    def __repr__(self) -> str:
        return (f"SemiActiveController({self.name}: correction={self.correction!r}, "
                f"damping_gain={self.damping_gain:g}, residual_force={self.residual_force:g} N, "
                f"frequency_source={self.frequency_source!r})")


def c1(**parameters) -> SemiActiveController:
    """C1: eqs. (1)-(7) without correction. Keyword arguments as :class:`SemiActiveController`."""
    return SemiActiveController(correction="none", **parameters)


def c2(**parameters) -> SemiActiveController:
    """C2: precise stiffness emulation, k*_des of (22) in (1). Arguments as :class:`SemiActiveController`."""
    return SemiActiveController(correction="stiffness", **parameters)


def c3(**parameters) -> SemiActiveController:
    """C3: precise damping emulation, Fc*_des of (26) in (1). Arguments as :class:`SemiActiveController`."""
    return SemiActiveController(correction="damping", **parameters)


# -- the design of the registry's entries C1-C3 (controllers.builtin_laws) -----------------------------------------

def design_semi_active(context, *, correction, damping_gain, frequency_source, residual_force, **options):
    """C1, C2 or C3 (``correction``: :data:`CORRECTIONS`) designed for the design context (controllers.registry)."""
    return SemiActiveController(
        correction=correction, damping_gain=damping_gain, primary_stiffness=context.primary_stiffness,
        nominal_mass_ratio=context.tmd_mass / context.modal_mass,
        bridge_angular_frequency=context.bridge_angular_frequency, tmd_mass=context.tmd_mass,
        spring_stiffness=context.spring_stiffness,
        residual_force=context.residual_force if residual_force is None else residual_force,
        sample_period=context.control_period, frequency_source=frequency_source, **options)
