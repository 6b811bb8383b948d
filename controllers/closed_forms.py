"""Closed forms of Weber & Maslanka (2014) for the MR-STMD, vectorised over numpy arrays.

Every function accepts scalars or arrays, broadcasts its arguments with the usual numpy rules and
returns a Python ``float`` when the result is a scalar (all inputs scalar or 0-d) and a
``numpy.ndarray`` otherwise. SI units throughout: N, m, s, kg, rad/s. Equation numbers are the
paper's, as written out in ``docs/model.md`` (§2-§4 and §8).

Notation used in the docstrings (docs/model.md §2-§3):

* ``k``  = k_des, the stiffness part of the desired force (1) [N/m], any sign;
* ``Fc`` = Fc_des, the friction amplitude of the desired force (1) [N];
* ``F0`` = the residual (0 A) damper force, a Coulomb force [N], ``F0 >= 0``;
* ``X``  = X_d, the stroke amplitude of the harmonic relative motion x_d = X sin(theta) [m];
* ``omega`` = omega_d, the angular frequency of that motion [rad/s].

With the ideal damper (1)+(7)+(8) and ``F0 >= 0`` the force on the up-stroke (xdot_d > 0) is
``max(k x + Fc, F0)`` and on the down-stroke ``min(k x - Fc, -F0)``; all the case boundaries of
(17), (18), (22) and (26) follow from where these two branches switch.

Nothing in this module guards against the singular limits of the closed forms (X -> 0 in
(17), (18) and (22)); that is the controller's job (docs/model.md §8), and each docstring states the limit.
"""

from __future__ import annotations

import numpy as np

__all__ = [
    "den_hartog_frequency_ratio",
    "den_hartog_damping_ratio",
    "apparent_mass_ratio",
    "desired_stiffness",
    "desired_viscous_damping",
    "desired_friction",
    "desired_force",
    "clipped_force",
    "ideal_damper_force",
    "friction_cycle_energy",
    "constraint_extra_energy",
    "equivalent_stiffness",
    "equivalent_damping",
    "corrected_stiffness",
    "corrected_friction",
    "first_harmonic_coefficients",
    "loop_dissipated_energy",
    "loop_equivalent_stiffness",
    "loop_equivalent_damping",
    "ideal_damper_cycle",
]


def _result(value):
    """Returns ``value`` as a float if it is 0-d, else as a float ndarray."""
    value = np.asarray(value, dtype=float)
    if value.ndim == 0:
        return value.item()
    return value


def _floats(*values):
    """Converts the arguments to float arrays (no broadcasting yet)."""
    return tuple(np.asarray(value, dtype=float) for value in values)


# ---------------------------------------------------------------------------------------------
# Den Hartog design and the frequency-adaptive targets, eqs (2)-(6)
# ---------------------------------------------------------------------------------------------


def den_hartog_frequency_ratio(mass_ratio):
    """Optimal frequency ratio of a TMD after Den Hartog (docs/model.md §1).

    Parameters
    ----------
    mass_ratio : float or array_like
        mu = m2 / m1 [-].

    Returns
    -------
    float or ndarray
        f2 / f1 = 1 / (1 + mu) [-]. The passive spring is then k2 = mu k1 / (1 + mu)^2.
    """
    (mu,) = _floats(mass_ratio)
    return _result(1.0 / (1.0 + mu))


def den_hartog_damping_ratio(mass_ratio):
    """Optimal damping ratio of a TMD after Den Hartog (docs/model.md §1, and eq. (6) with mu_w).

    Parameters
    ----------
    mass_ratio : float or array_like
        mu (or the apparent mass ratio mu_w of (3)) [-], ``>= 0``.

    Returns
    -------
    float or ndarray
        zeta2 = sqrt(3 mu / (8 (1 + mu)^3)) [-]. Den Hartog's convention is c2 = 2 zeta2 m2 omega1,
        i.e. the critical damping is referred to the primary frequency, as in (5).
    """
    (mu,) = _floats(mass_ratio)
    return _result(np.sqrt(3.0 * mu / (8.0 * (1.0 + mu) ** 3)))


def apparent_mass_ratio(mass_ratio, estimated_frequency, bridge_angular_frequency):
    """Frequency-dependent mass ratio, eq. (3).

    mu_w is the mass ratio the bridge would have if its frequency change from omega1 to omega_w
    came from a modal-mass change at constant modal stiffness k1.

    Parameters
    ----------
    mass_ratio : float or array_like
        Nominal mu = m2 / m1 [-].
    estimated_frequency : float or array_like
        omega_w, the actual (estimated) angular frequency of the primary structure [rad/s].
    bridge_angular_frequency : float or array_like
        omega1, the nominal first angular resonance frequency [rad/s], ``> 0``.

    Returns
    -------
    float or ndarray
        mu_w = mu (omega_w / omega1)^2 [-].
    """
    mu, omega_w, omega_1 = _floats(mass_ratio, estimated_frequency, bridge_angular_frequency)
    return _result(mu * (omega_w / omega_1) ** 2)


def desired_stiffness(primary_stiffness, mass_ratio, estimated_frequency, bridge_angular_frequency,
                      spring_stiffness):
    """Desired (controlled) stiffness of the damper force, eqs. (2)-(3).

    Parameters
    ----------
    primary_stiffness : float or array_like
        k1, modal stiffness of the primary structure [N/m].
    mass_ratio : float or array_like
        Nominal mu = m2 / m1 [-].
    estimated_frequency : float or array_like
        omega_w [rad/s].
    bridge_angular_frequency : float or array_like
        omega1 [rad/s].
    spring_stiffness : float or array_like
        k2, the passive spring of the MR-STMD [N/m].

    Returns
    -------
    float or ndarray
        k_des = k1 mu_w / (mu_w + 1)^2 - k2 [N/m]: zero at omega_w = omega1 when k2 is the Den
        Hartog spring, negative below, positive above. With k1 = m1 omega1^2 the MR-STMD's natural
        frequency sqrt((k2 + k_des) / m2) is then omega_w / (1 + mu_w) (docs/model.md §2).
    """
    k1, k2 = _floats(primary_stiffness, spring_stiffness)
    mu_w = np.asarray(apparent_mass_ratio(mass_ratio, estimated_frequency, bridge_angular_frequency))
    return _result(k1 * mu_w / (mu_w + 1.0) ** 2 - k2)


def desired_viscous_damping(damping_gain, tmd_mass, mass_ratio, estimated_frequency,
                            bridge_angular_frequency):
    """Desired viscous damping coefficient, eqs. (5)-(6).

    Parameters
    ----------
    damping_gain : float or array_like
        beta (1 = nominal Den Hartog damping; 0.7 and 0.5 in the paper) [-].
    tmd_mass : float or array_like
        m2 [kg].
    mass_ratio : float or array_like
        Nominal mu [-].
    estimated_frequency : float or array_like
        omega_w [rad/s].
    bridge_angular_frequency : float or array_like
        omega1 [rad/s].

    Returns
    -------
    float or ndarray
        c_des = beta 2 zeta2_w m2 omega_w [N s/m] with zeta2_w = sqrt(3 mu_w / (8 (mu_w + 1)^3)).
    """
    beta, m2, omega_w = _floats(damping_gain, tmd_mass, estimated_frequency)
    mu_w = apparent_mass_ratio(mass_ratio, omega_w, bridge_angular_frequency)
    zeta_w = np.asarray(den_hartog_damping_ratio(mu_w))
    return _result(beta * 2.0 * zeta_w * m2 * omega_w)


def desired_friction(desired_damping, estimated_frequency, stroke_amplitude):
    """Desired friction amplitude, energy-equivalent to a viscous damper, eq. (4).

    A friction force Fc sgn(xdot) dissipates 4 Fc X per harmonic cycle (12), a viscous damper
    pi c omega X^2; equating them gives the amplitude-proportional friction.

    Parameters
    ----------
    desired_damping : float or array_like
        c_des [N s/m].
    estimated_frequency : float or array_like
        omega_w [rad/s].
    stroke_amplitude : float or array_like
        X_d [m].

    Returns
    -------
    float or ndarray
        Fc_des = (pi / 4) c_des omega_w X_d [N].
    """
    c, omega, amplitude = _floats(desired_damping, estimated_frequency, stroke_amplitude)
    return _result(0.25 * np.pi * c * omega * amplitude)


# ---------------------------------------------------------------------------------------------
# Desired, clipped and actual force, eqs (1), (7), (8)
# ---------------------------------------------------------------------------------------------


def desired_force(stiffness, friction, stroke, stroke_velocity):
    """Desired stiffness + friction force, eq. (1).

    Parameters
    ----------
    stiffness : float or array_like
        k_des (or the corrected k*_des) [N/m].
    friction : float or array_like
        Fc_des (or the corrected Fc*_des) [N].
    stroke, stroke_velocity : float or array_like
        x_d [m] and xdot_d [m/s].

    Returns
    -------
    float or ndarray
        f_des = k x_d + Fc sgn(xdot_d) [N], with sgn(0) = 0.
    """
    k, fc, x, v = _floats(stiffness, friction, stroke, stroke_velocity)
    return _result(k * x + fc * np.sign(v))


def clipped_force(desired_force, stroke_velocity):
    """Semi-active clipping, eq. (7).

    Parameters
    ----------
    desired_force : float or array_like
        f_des [N], counted against the relative motion (it dissipates where f xdot_d > 0).
    stroke_velocity : float or array_like
        xdot_d [m/s].

    Returns
    -------
    float or ndarray
        f_clip = f_des where f_des xdot_d > 0, else 0 [N]. At xdot_d == 0 the result is 0, so
        f_clip xdot_d >= 0 always: the clipped force never supplies energy.
    """
    force, v = _floats(desired_force, stroke_velocity)
    return _result(np.where(force * v > 0.0, force, 0.0))


def ideal_damper_force(clipped, stroke_velocity, residual_force):
    """Force of the ideal MR damper with a Coulomb residual force, eq. (8).

    Parameters
    ----------
    clipped : float or array_like
        f_clip of (7) [N].
    stroke_velocity : float or array_like
        xdot_d [m/s].
    residual_force : float or array_like
        F0 >= 0 [N], the 0 A force.

    Returns
    -------
    float or ndarray
        f_act [N]: F0 where f_clip < F0 and xdot_d > 0; -F0 where f_clip > -F0 and xdot_d < 0;
        f_clip otherwise.

    Notes
    -----
    At xdot_d == 0 the residual force is a Coulomb force with sgn(0) = 0: the result is 0 when
    |f_clip| <= F0 and f_clip otherwise. With f_clip from (7), f_clip is 0 at xdot_d == 0, so the
    force there is 0 (the literal (8) gives the same). The force is always dissipative,
    f_act xdot_d >= 0, for F0 >= 0 and f_clip from (7).
    """
    force, v, f0 = _floats(clipped, stroke_velocity, residual_force)
    result = np.where(
        v > 0.0,
        np.where(force < f0, f0, force),
        np.where(v < 0.0, np.where(force > -f0, -f0, force), np.where(np.abs(force) <= f0, 0.0, force)),
    )
    return _result(result)


# ---------------------------------------------------------------------------------------------
# Equivalent stiffness and damping of the constrained force, eqs (12)-(18)
# ---------------------------------------------------------------------------------------------


def friction_cycle_energy(friction, stroke_amplitude):
    """Energy a friction force Fc sgn(xdot) dissipates per harmonic cycle, eq. (12).

    Parameters
    ----------
    friction : float or array_like
        Fc [N].
    stroke_amplitude : float or array_like
        X [m].

    Returns
    -------
    float or ndarray
        E_F = 4 Fc X [J].
    """
    fc, amplitude = _floats(friction, stroke_amplitude)
    return _result(4.0 * fc * amplitude)


def constraint_extra_energy(stiffness, friction, stroke_amplitude, residual_force):
    """Extra cycle energy dissipated because of clipping and F0, eq. (13).

    Parameters
    ----------
    stiffness, friction, stroke_amplitude, residual_force : float or array_like
        k [N/m] (non-zero), Fc [N], X [m], F0 [N].

    Returns
    -------
    float or ndarray
        dE = |k| X^2 + (F0 - Fc)^2 / |k| + 2 (F0 - Fc) X [J].

    Notes
    -----
    (13) holds in the middle (constrained) case Fc - |k| X < F0 < Fc + |k| X only, where
    E_F + dE = pi omega X^2 c_equiv of (18). In the unconstrained case the extra energy is 0 and
    in the last case 4 (F0 - Fc) X; (13) is not those values. Infinite for k == 0.
    """
    k, fc, amplitude, f0 = _floats(stiffness, friction, stroke_amplitude, residual_force)
    abs_k = np.abs(k)
    with np.errstate(divide="ignore", invalid="ignore"):
        extra = abs_k * amplitude**2 + (f0 - fc) ** 2 / abs_k + 2.0 * (f0 - fc) * amplitude
    return _result(extra)


def _cases(abs_k, fc, amplitude, f0):
    """Masks of the three cases of (17)/(18): unconstrained, constrained (middle), last.

    The boundaries are inclusive in the outer cases, as in docs/model.md: case 1 ``F0 <= Fc - |k| X``,
    case 3 ``F0 >= Fc + |k| X``. For k == 0 both hold at F0 == Fc; case 1 takes precedence there.
    """
    reach = abs_k * amplitude
    unconstrained = f0 <= fc - reach
    last = (f0 >= fc + reach) & ~unconstrained
    middle = ~unconstrained & ~last
    return unconstrained, middle, last


def equivalent_stiffness(stiffness, friction, stroke_amplitude, residual_force):
    """Equivalent (energy-based) stiffness of the constrained force, eq. (17) (also (20)).

    The paper defines it from the potential energy stored and released over half a cycle; in the
    form of docs/model.md §8, k_equiv X^2 = integral_0^X (f_up + f_down) dx (see
    :func:`loop_equivalent_stiffness`). It is *not* the first-harmonic coefficient.

    Parameters
    ----------
    stiffness : float or array_like
        k (k_des, or k*_des for (20)) [N/m], any sign.
    friction : float or array_like
        Fc [N].
    stroke_amplitude : float or array_like
        X [m], ``> 0``.
    residual_force : float or array_like
        F0 [N], ``>= 0``.

    Returns
    -------
    float or ndarray
        k_equiv [N/m]:

        * k                                                         if F0 <= Fc - |k| X
        * k/2 + sgn(k)(Fc - F0)/X - sgn(Fc - F0)(Fc - F0)^2/(2 k X^2)  if Fc - |k| X < F0 < Fc + |k| X
        * 0                                                         if F0 >= Fc + |k| X

    Notes
    -----
    Continuous across both boundaries. Inside the constrained cases 0 <= k_equiv/k < 1. For
    k == 0 the middle case is empty and the result is 0. The middle case has 1/X terms: it is
    not guarded against X -> 0.
    """
    k, fc, amplitude, f0 = _floats(stiffness, friction, stroke_amplitude, residual_force)
    k, fc, amplitude, f0 = np.broadcast_arrays(k, fc, amplitude, f0)
    unconstrained, middle, _ = _cases(np.abs(k), fc, amplitude, f0)
    d = fc - f0
    with np.errstate(divide="ignore", invalid="ignore"):
        constrained = 0.5 * k + np.sign(k) * d / amplitude - np.sign(d) * d**2 / (2.0 * k * amplitude**2)
    result = np.where(unconstrained, k, np.where(middle, constrained, 0.0))
    return _result(result)


def equivalent_damping(stiffness, friction, stroke_amplitude, residual_force, angular_frequency,
                       desired_damping=None):
    """Equivalent viscous damping of the constrained force, eq. (18) (also (24)).

    c_equiv = (energy dissipated per cycle) / (pi omega X^2), the loop area of the force over
    pi omega X^2 (see :func:`loop_dissipated_energy`). It equals the first-harmonic damping.

    Parameters
    ----------
    stiffness : float or array_like
        k [N/m], any sign.
    friction : float or array_like
        Fc [N].
    stroke_amplitude : float or array_like
        X [m], ``> 0``.
    residual_force : float or array_like
        F0 [N], ``>= 0``.
    angular_frequency : float or array_like
        omega_d [rad/s], ``> 0``.
    desired_damping : float or array_like, optional
        c_des [N s/m], returned in the unconstrained case as (18) states. If omitted, the
        energy equivalent of the friction, 4 Fc / (pi omega X), is used; that is what c_des is when
        Fc comes from (4) with omega_w = omega_d, and it is the right value for a corrected Fc*.

    Returns
    -------
    float or ndarray
        c_equiv [N s/m]:

        * c_des                                                     if F0 <= Fc - |k| X
        * [|k| X + 2 (F0 + Fc) + (F0 - Fc)^2 / (|k| X)] / (pi omega X)  if Fc - |k| X < F0 < Fc + |k| X
        * 4 F0 / (pi omega X)                                       if F0 >= Fc + |k| X

    Notes
    -----
    The middle case equals (E_F + dE) / (pi omega X^2) with (12) and (13). The result is
    continuous across both boundaries when c_des = 4 Fc / (pi omega X). For k == 0 the middle
    case is empty. No guard against X -> 0.
    """
    k, fc, amplitude, f0, omega = _floats(stiffness, friction, stroke_amplitude, residual_force,
                                          angular_frequency)
    if desired_damping is None:
        with np.errstate(divide="ignore", invalid="ignore"):
            c_des = 4.0 * fc / (np.pi * omega * amplitude)
    else:
        (c_des,) = _floats(desired_damping)
    k, fc, amplitude, f0, omega, c_des = np.broadcast_arrays(k, fc, amplitude, f0, omega, c_des)
    abs_k = np.abs(k)
    unconstrained, middle, _ = _cases(abs_k, fc, amplitude, f0)
    denominator = np.pi * omega * amplitude
    with np.errstate(divide="ignore", invalid="ignore"):
        reach = abs_k * amplitude
        constrained = (reach + 2.0 * (f0 + fc) + (f0 - fc) ** 2 / reach) / denominator
        residual_only = 4.0 * f0 / denominator
    result = np.where(unconstrained, c_des, np.where(middle, constrained, residual_only))
    return _result(result)


# ---------------------------------------------------------------------------------------------
# Compensation methods C2 and C3, eqs (22) and (26)
# ---------------------------------------------------------------------------------------------


def corrected_stiffness(desired_stiffness, friction, stroke_amplitude, residual_force):
    """Corrected desired stiffness for precise stiffness emulation (C2), eq. (22).

    k*_des is the stiffness to put into (1) so that the equivalent stiffness (17)/(20) of the
    constrained force equals k_des.

    Parameters
    ----------
    desired_stiffness : float or array_like
        k_des [N/m], any sign.
    friction : float or array_like
        Fc_des [N].
    stroke_amplitude : float or array_like
        X_d [m], ``> 0``.
    residual_force : float or array_like
        F0 [N], ``>= 0``.

    Returns
    -------
    float or ndarray
        k*_des [N/m]:

        * k_des  if |k_des| <= (Fc - F0) / X
        * sgn(k_des)/X [-(Fc - F0 - X|k_des|) + sqrt((Fc - F0 - X|k_des|)^2 + sgn(Fc - F0)(Fc - F0)^2)]
          otherwise.

    Notes
    -----
    Continuous at the boundary. The square-root argument is >= 0 for every sign of Fc - F0
    (for Fc < F0 it is X|k|(X|k| + 2(F0 - Fc))); it is clipped at 0 only to absorb rounding.
    The result has the sign of k_des and |k*| >= |k_des|; k_des == 0 gives 0.

    Unbounded as X -> 0 while F0 > Fc: |k*| ~ (F0 - Fc)/X (1 + sqrt(2 |k_des| X/(F0 - Fc))), just
    above the boundary |k*| X = F0 - Fc of the zero-stiffness case. For negative k_des it can
    ask for k* < -k2 (negative net stiffness of the MR-STMD). No guard here: the controller clamps.
    """
    k, fc, amplitude, f0 = _floats(desired_stiffness, friction, stroke_amplitude, residual_force)
    k, fc, amplitude, f0 = np.broadcast_arrays(k, fc, amplitude, f0)
    d = fc - f0
    abs_k = np.abs(k)
    unconstrained = abs_k * amplitude <= d
    gap = d - amplitude * abs_k
    discriminant = np.maximum(gap**2 + np.sign(d) * d**2, 0.0)
    with np.errstate(divide="ignore", invalid="ignore"):
        corrected = np.sign(k) / amplitude * (-gap + np.sqrt(discriminant))
    return _result(np.where(unconstrained, k, corrected))


def corrected_friction(desired_friction, desired_stiffness, stroke_amplitude, residual_force,
                       angular_frequency, desired_damping=None):
    """Corrected desired friction for precise damping emulation (C3), eq. (26).

    Fc*_des is the friction amplitude to put into (1) so that the equivalent damping (18)/(24) of
    the constrained force equals c_des.

    Parameters
    ----------
    desired_friction : float or array_like
        Fc_des [N]; selects the case.
    desired_stiffness : float or array_like
        k_des [N/m], any sign.
    stroke_amplitude : float or array_like
        X_d [m].
    residual_force : float or array_like
        F0 [N], ``>= 0``.
    angular_frequency : float or array_like
        omega_d [rad/s].
    desired_damping : float or array_like, optional
        c_des [N s/m], the damping to reach. Default: 4 Fc_des / (pi omega X), i.e. (4) inverted.

    Returns
    -------
    float or ndarray
        Fc*_des [N]:

        * Fc_des                                                         if Fc_des >= F0 + |k| X
        * F0 - |k| X + sqrt(|k| pi omega X^2 c_des - 4 |k| X F0)           if F0 <= Fc_des < F0 + |k| X
        * F0 - |k| X  (the least damping reachable; can be negative)       if Fc_des < F0

    Notes
    -----
    With c_des consistent with Fc_des (c_des = 4 Fc_des/(pi omega X)) the square-root argument is
    4 |k| X (Fc_des - F0) >= 0 in the middle case, and the result is continuous at both
    boundaries. With an inconsistent c_des below the least reachable damping 4 F0 /(pi omega X)
    the argument is negative: it is clipped at 0, which returns F0 - |k| X, the same least-error
    value as the last case. For k == 0 the middle case is empty.
    """
    fc, k, amplitude, f0, omega = _floats(desired_friction, desired_stiffness, stroke_amplitude,
                                          residual_force, angular_frequency)
    if desired_damping is None:
        with np.errstate(divide="ignore", invalid="ignore"):
            c_des = 4.0 * fc / (np.pi * omega * amplitude)
    else:
        (c_des,) = _floats(desired_damping)
    fc, k, amplitude, f0, omega, c_des = np.broadcast_arrays(fc, k, amplitude, f0, omega, c_des)
    reach = np.abs(k) * amplitude
    with np.errstate(invalid="ignore"):
        argument = np.maximum(reach * (np.pi * omega * amplitude * c_des - 4.0 * f0), 0.0)
    lowest = f0 - reach
    result = np.where(fc >= f0 + reach, fc, np.where(fc >= f0, lowest + np.sqrt(argument), lowest))
    return _result(result)


# ---------------------------------------------------------------------------------------------
# Evaluating one sampled cycle by the paper's (energy) and by the first-harmonic definitions
# ---------------------------------------------------------------------------------------------


def _closed(values):
    """Appends the first sample so that the samples form a closed cycle."""
    values = np.asarray(values, dtype=float)
    if values.ndim != 1 or values.size < 3:
        raise ValueError(f"expected a 1-d array of at least 3 samples of one cycle, got shape {values.shape}")
    return np.append(values, values[0])


def first_harmonic_coefficients(phase, force, amplitude, angular_frequency):
    """Describing-function (first-harmonic) stiffness and damping of one cycle (docs/model.md §6).

    With x = X sin(theta), xdot = X omega cos(theta):

        k_1h = 1/(pi X) * integral_0^{2 pi} f sin(theta) dtheta
        c_1h = 1/(pi omega X) * integral_0^{2 pi} f cos(theta) dtheta

    Parameters
    ----------
    phase : array_like, shape (n,)
        theta samples, increasing, covering exactly one period: the cycle is closed by wrapping
        from the last sample to the first plus 2 pi. Either leave out the end point (e.g. the
        cell-centred samples of :func:`ideal_damper_cycle`) or include it (theta[-1] =
        theta[0] + 2 pi): both work.
    force : array_like, shape (n,)
        Force samples at ``phase`` [N].
    amplitude : float
        X [m], ``> 0``.
    angular_frequency : float
        omega [rad/s], ``> 0``.

    Returns
    -------
    stiffness : float
        k_1h [N/m].
    damping : float
        c_1h [N s/m].

    Notes
    -----
    Trapezoidal rule over the closed cycle (for uniform samples without end point this is the
    rectangle rule, spectrally accurate for smooth forces; second order with kinks, and with
    jumps that fall halfway between samples). Because dx = X cos(theta) dtheta, c_1h is exactly
    the loop area over pi omega X^2, i.e. the paper's c_equiv; k_1h differs from (17) inside the
    constrained case.
    """
    theta = _closed(phase)
    theta[-1] += 2.0 * np.pi
    f = _closed(force)
    if theta.shape != f.shape:
        raise ValueError(f"phase and force must have the same shape, got {theta.size - 1} and {f.size - 1}")
    stiffness = np.trapezoid(f * np.sin(theta), theta) / (np.pi * amplitude)
    damping = np.trapezoid(f * np.cos(theta), theta) / (np.pi * angular_frequency * amplitude)
    return float(stiffness), float(damping)


def loop_dissipated_energy(displacement, force):
    """Energy dissipated over one sampled force-displacement loop: the loop area, closed integral f dx.

    Parameters
    ----------
    displacement : array_like, shape (n,)
        x_d samples over one cycle [m], in time order; the loop is closed from the last sample
        back to the first (a repeated end point adds nothing).
    force : array_like, shape (n,)
        Damper force at those samples [N], against the relative motion (docs/model.md §2).

    Returns
    -------
    float
        closed integral f dx [J], > 0 for a dissipative force. Divide by pi omega X^2 for the
        paper's c_equiv (18) (see :func:`loop_equivalent_damping`).

    Notes
    -----
    Trapezoidal rule in x over the closed polygon. For the ideal force (8) the force jumps only at
    the turning points, where dx -> 0, and is piecewise linear in x on each stroke, so the error
    is second order in the sample spacing and comes only from the kinks.
    """
    x = _closed(displacement)
    f = _closed(force)
    if x.shape != f.shape:
        raise ValueError(f"displacement and force must have the same shape, got {x.size - 1} and {f.size - 1}")
    return float(np.sum(0.5 * (f[1:] + f[:-1]) * np.diff(x)))


def _signed_absolute_integrals(x, f):
    """Returns closed integral f sgn(x) |dx| and closed integral |x| |dx| of a closed polyline.

    Both integrands jump or kink at x = 0, so each segment that crosses zero is split there
    (linear interpolation of f), which keeps the trapezoidal rule second order.
    """
    x0, x1 = x[:-1], x[1:]
    f0, f1 = f[:-1], f[1:]
    crossing = x0 * x1 < 0.0
    # Segments on one side of zero (or touching it): sgn(x)|dx| = sgn(x0 + x1) |x1 - x0|.
    side = np.sign(x0 + x1)
    stiffness_part = np.where(crossing, 0.0, 0.5 * (f0 + f1) * side * np.abs(x1 - x0))
    square_part = np.where(crossing, 0.0, 0.5 * (np.abs(x0) + np.abs(x1)) * np.abs(x1 - x0))
    # Crossing segments: from x0 to 0 (measure |x0|, sign of x0), then from 0 to x1.
    with np.errstate(divide="ignore", invalid="ignore"):
        t = np.where(crossing, x0 / (x0 - x1), 0.0)
    f_zero = f0 + t * (f1 - f0)
    stiffness_part = stiffness_part + np.where(crossing, 0.5 * (f0 + f_zero) * x0 + 0.5 * (f_zero + f1) * x1, 0.0)
    square_part = square_part + np.where(crossing, 0.5 * (x0**2 + x1**2), 0.0)
    return float(np.sum(stiffness_part)), float(np.sum(square_part))


def loop_equivalent_stiffness(displacement, force):
    """Equivalent stiffness of one sampled loop by the paper's energy definition (17) (docs/model.md §8).

    For a loop symmetric about the origin, k_equiv X^2 = integral_0^X (f_up + f_down) dx. For any
    closed loop this is generalised, over both signs of x, to

        k_equiv = closed integral f sgn(x) |dx|  /  closed integral |x| |dx|,

    which equals the definition above for a symmetric loop (the denominator is then 2 X^2), is
    exact for any linear spring k x, and is blind to Coulomb friction F sgn(xdot) on any closed
    loop. x is measured from the spring's zero; remove any offset before calling.

    Parameters
    ----------
    displacement : array_like, shape (n,)
        x_d samples over one cycle [m], in time order (closed from the last sample to the first).
    force : array_like, shape (n,)
        Damper force [N].

    Returns
    -------
    float
        k_equiv [N/m].
    """
    x = _closed(displacement)
    f = _closed(force)
    if x.shape != f.shape:
        raise ValueError(f"displacement and force must have the same shape, got {x.size - 1} and {f.size - 1}")
    numerator, denominator = _signed_absolute_integrals(x, f)
    return numerator / denominator


def loop_equivalent_damping(displacement, force, angular_frequency):
    """Equivalent viscous damping of one sampled loop by the paper's definition (18).

    Parameters
    ----------
    displacement, force : array_like, shape (n,)
        One cycle, as for :func:`loop_dissipated_energy`.
    angular_frequency : float
        omega_d of the cycle [rad/s].

    Returns
    -------
    float
        c_equiv = loop area / (pi omega X^2) [N s/m], with X^2 = (1/2) closed integral |x| |dx|
        (= X^2 for a loop from -X to X; the mean of the two squared half-amplitudes otherwise).
    """
    x = _closed(displacement)
    f = _closed(force)
    _, twice_square = _signed_absolute_integrals(x, f)
    return loop_dissipated_energy(displacement, force) / (np.pi * angular_frequency * 0.5 * twice_square)


def ideal_damper_cycle(stiffness, friction, stroke_amplitude, residual_force, angular_frequency,
                       samples=4000):
    """Force of the ideal damper, (1) + (7) + (8), over one harmonic cycle x = X sin(theta).

    Parameters
    ----------
    stiffness : float
        k in (1) [N/m].
    friction : float
        Fc in (1) [N].
    stroke_amplitude : float
        X [m].
    residual_force : float
        F0 [N], ``>= 0``.
    angular_frequency : float
        omega [rad/s].
    samples : int, optional
        Number of samples, a positive multiple of 4 (default 4000).

    Returns
    -------
    theta : ndarray, shape (samples,)
        Cell-centred phases (i + 1/2) 2 pi / samples, i = 0 .. samples-1: one period without end
        point. No sample falls on a turning point (where sgn(xdot) is undefined) and the force
        jumps there fall halfway between samples, which keeps the integrals of
        :func:`first_harmonic_coefficients` and of the loop functions second order.
    x : ndarray
        X sin(theta) [m].
    xdot : ndarray
        X omega cos(theta) [m/s].
    force : ndarray
        f_act of (8) [N].
    """
    samples = int(samples)
    if samples < 4 or samples % 4:
        raise ValueError(f"samples = {samples} must be a positive multiple of 4")
    theta = (np.arange(samples) + 0.5) * (2.0 * np.pi / samples)
    x = stroke_amplitude * np.sin(theta)
    xdot = stroke_amplitude * angular_frequency * np.cos(theta)
    demand = desired_force(stiffness, friction, x, xdot)
    force = ideal_damper_force(clipped_force(demand, xdot), xdot, residual_force)
    return theta, x, xdot, np.asarray(force)
