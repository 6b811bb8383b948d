"""The built-in control laws, as the registry holds them (controllers.registry): names, parameters, defaults,
summaries, sources and labels, declared once, here.

Nothing here imports numba, scipy or the laws' modules: each law's design is a
:class:`controllers.registry.DesignFrom` naming the module of its controller and compiled kernels
(controllers.passive, semi_active, groundhook, skyhook, clipped_optimal), imported when the law is first designed.
Listing the laws, their options and help (``twin laws``, ``twin frf --help``) thus compiles no kernel. The laws'
modules take the constants they share with their declarations (CORRECTIONS, SWITCHING_LAWS, ...) from here.
"""

from __future__ import annotations

from controllers.registry import DesignFrom, Law, LawParameter, register

__all__ = ["DAMPING_GAIN", "CORRECTIONS", "FREQUENCY_SOURCES", "SEMI_ACTIVE_PARAMETERS", "SWITCHING_LAWS",
           "FRICTION_LAWS", "DEFAULT_HIGH", "DEFAULT_LOW", "REFERENCE_AMPLITUDE_RATIO", "MODEL_ERROR_RATIO",
           "DISTURBANCE_RATIO", "CLIPPED_OPTIMAL_PARAMETERS"]

_PASSIVE = "controllers.passive"


# -- the locked reference and the passive TMDs (controllers.passive) -----------------------------------------------

#: beta, the multiple of Den Hartog's c2 of the passive TMDs (and of the desired damping (5) of C1-C3).
DAMPING_GAIN = LawParameter("damping_gain", "", "beta: multiplies Den Hartog's c2 (the passive TMDs) or the desired "
                            "damping (5) (C1-C3)", default=1.0, minimum=0.0, maximum=100.0)


def _passive_label(values: dict, classical: bool, name: str = "passive") -> str:
    kind = "classical" if classical and name == "passive" else "emulated"
    return f"passive TMD {values['damping_gain']:g} c2 ({kind})"


register(Law(
    "none", "the MR-STMD locked to the deck: the bridge without a working TMD (the reference)",
    design=DesignFrom(_PASSIVE, "design_locked"), family="reference", label=lambda values, classical: "MR-STMD locked",
    linear=True))
register(Law(
    "passive", "the passive TMD f = damping_gain c2 xdot_d: with the ideal damper the classical TMD's continuous oil "
    "damper, with the real MR damper emulated by it (section 5.3.1)",
    design=DesignFrom(_PASSIVE, "design_passive"),
    parameters=(DAMPING_GAIN,), family="passive", source="Den Hartog, Mechanical Vibrations (1956): c2 = 2 zeta2 m2 "
    "omega1, zeta2 = sqrt(3 mu / (8 (1 + mu)^3))", label=_passive_label, compare=("passive 1.0 c2", {"damping_gain": 1.0}),
    linear=True))
register(Law(
    "passive_emulated", "the passive TMD emulated by the damper with any damper: asked for damping_gain c2 xdot_d at "
    "every control tick, sampled and held",
    design=DesignFrom(_PASSIVE, "design_passive_emulated"),
    parameters=(DAMPING_GAIN,), family="passive", source="Den Hartog, Mechanical Vibrations (1956)",
    label=lambda values, classical: _passive_label(values, classical, "passive_emulated"),
    linear=True))


# -- the paper's laws C1-C3 (controllers.semi_active) --------------------------------------------------------------

#: Allowed ``correction`` values and the name of the control law each one gives.
CORRECTIONS = {"none": "C1", "stiffness": "C2", "damping": "C3"}
#: Allowed ``frequency_source`` values.
FREQUENCY_SOURCES = ("zero_crossings", "known")

#: The parameters of C1-C3 besides the damping gain, with the defaults of SemiActiveController
#: (controllers.semi_active).
SEMI_ACTIVE_PARAMETERS = (
    DAMPING_GAIN,
    LawParameter("frequency_source", "", "where omega_w comes from: the zero crossings of x_d (the paper's "
                 "estimator, low-pass filtered) or the known excitation frequency", default="zero_crossings",
                 choices=FREQUENCY_SOURCES),
    LawParameter("residual_force", "N", "the F0 the corrections (22), (26) assume", default=None,
                 default_text="the damper's F0", maximum=1e8),
    LawParameter("filter_time_constant", "s", "time constant of the zero-crossing frequency's filter", default=5.0,
                 maximum=1e4),
    LawParameter("hysteresis", "m", "half-width of the estimators' zero-crossing band", default=1e-4, maximum=10.0),
    LawParameter("minimum_amplitude", "m", "floor of the stroke amplitude X_d", default=1e-4, maximum=10.0,
                 strict_minimum=True),
    LawParameter("initial_amplitude", "m", "X_d before the first completed half cycle", default=1e-3, maximum=10.0),
)


_PAPER_SUMMARIES = {"C1": "stiffness + friction f = k_des x_d + Fc_des sgn(xdot_d), eqs. (1)-(6), retuned to the "
                          "estimated frequency, uncorrected",
                    "C2": "C1 with the precise stiffness k*_des of eq. (22), correcting clipping (7) and F0 (8)",
                    "C3": "C1 with the precise friction Fc*_des of eq. (26), correcting clipping (7) and F0 (8)"}
for _correction, _name in CORRECTIONS.items():
    register(Law(
        _name, _PAPER_SUMMARIES[_name], parameters=SEMI_ACTIVE_PARAMETERS,
        design=DesignFrom("controllers.semi_active", "design_semi_active", (("correction", _correction),)),
        family="paper", source="Weber & Maslanka (2014), Smart Mater. Struct. 23 015019",
        label=lambda values, classical, name=_name: f"{name}, damping gain {values['damping_gain']:g}",
        compare=(f"{_name} 0.7", {"damping_gain": 0.7})))


# -- OpenFAST's switching laws (controllers.groundhook) ------------------------------------------------------------

#: The laws by name and their code in the compiled kernel (OpenFAST's StC_SA_MODE).
SWITCHING_LAWS = {"groundhook_velocity": 1, "groundhook_inverse_velocity": 2, "groundhook_displacement": 3,
                  "phase_friction": 4, "phase_damping": 5}
#: The laws whose C_HIGH and C_LOW are friction forces [N] (the others: damping coefficients [N s/m]).
FRICTION_LAWS = ("phase_friction",)

#: The default C_HIGH and C_LOW of each switching law: for the damping laws multiples of Den Hartog's c2 of the
#: design bridge (so they carry to any bridge; 77.89 N s/m on the nominal one), for 'phase_friction' of the
#: device's rated force (TmdParameters.rated_force, 40 N for the prototype). Chosen with the twin for the device
#: as built (twin.studies.compare.tuning_jobs, ``twin compare --quick --tune``; docs/compare_quick_tuning.csv):
#: nominal bridge, the ideal damper LIMITED to the rated 40 N (force_limit='rated'), F0 = 2 N, Fw = 230 N, quick
#: settings (0.05 Hz grid, stepped sine, dwells 5-30 s, so the maxima are good to a few per cent); C_HIGH 0.25-8
#: c2 x C_LOW 0/0.5/1 c2 (displacement, phase/damping), 0.5-4 c2 x C_LOW 0.25/0.5/1 c2 (velocity ground hooks),
#: 0.25-1 x rated x C_LOW 0/0.1 x rated (phase/friction); 122 FRFs (68 of the scan, 54 of the comparison) in
#: 972 s on the shared 2-core machine, 2 threads. Rule: the lowest FRF maximum X1 k1 / Fw among the points where
#: the law switches (C_HIGH > C_LOW), and where the curve is flat to 2 % the smallest such C_HIGH. For reference,
#: the classical passive TMD at 1 c2: 10.48 (10.56 for C_HIGH = C_LOW = 1 c2 in the scan, F0 = 2 N). Findings:
#: - velocity ground hooks: with C_LOW = 0 an undamped coupled mode drives them out of the travel (xdot_d xdot_1
#:   keeps its sign there, the law stays at C_LOW); the maximum falls as C_LOW rises (0.25 -> 1 c2) and as C_HIGH
#:   falls to C_LOW, the best being the passive corner C_HIGH = C_LOW = 1 c2 (10.56): switching does not help.
#:   Default C_HIGH 2 c2, C_LOW 1 c2 (the C_LOW edge of the scan): 12.44 (velocity), 11.94 (inverse), 40 N.
#: - displacement ground hook and phase/damping (the same law here): C_LOW matters most (C_LOW = 0: 21.99 at
#:   best). Default C_HIGH 8 c2 (the scan's edge; 9.11 at 4 c2, the maximum still falling), C_LOW 0.5 c2:
#:   8.75, the damper at its 40 N (17 % below the passive TMD).
#: - phase/friction: the lowest maximum at the rated force (the device cannot give more) with the LOW friction
#:   0.1 x rated (4 N), both scan edges: 19.33 (21.58 with C_LOW = 0; 0.25 x rated leaves the travel).
DEFAULT_HIGH = {"groundhook_velocity": 2.0, "groundhook_inverse_velocity": 2.0, "groundhook_displacement": 8.0,
                "phase_friction": 1.0, "phase_damping": 8.0}
DEFAULT_LOW = {"groundhook_velocity": 1.0, "groundhook_inverse_velocity": 1.0, "groundhook_displacement": 0.5,
               "phase_friction": 0.1, "phase_damping": 0.5}


_SWITCHING_SUMMARIES = {
    "groundhook_velocity": "C_HIGH where xdot_d xdot_1 <= 0, else C_LOW: f = c xdot_d (OpenFAST GH_vel)",
    "groundhook_inverse_velocity": "C_HIGH where xdot_d xdot_1 >= 0: f = c xdot_d (OpenFAST GH_invVel)",
    "groundhook_displacement": "C_HIGH where xdot_d x1 <= 0: f = c xdot_d (OpenFAST GH_disp)",
    "phase_friction": "friction C_HIGH sgn(xdot_d) under the phase condition, else C_LOW (OpenFAST Ph_FF)",
    "phase_damping": "C_HIGH xdot_d under the phase condition, else C_LOW xdot_d (OpenFAST Ph_DF)",
}


def _gain(name: str, which: str, table: dict) -> LawParameter:
    friction = name in FRICTION_LAWS
    scale = "x the rated force" if friction else "c2 of the design bridge"
    return LawParameter(
        which, "N" if friction else "N s/m", f"{which.upper()} of the switching law", maximum=1e9,
        default=lambda context: table[name] * (context.rated_force if friction else context.den_hartog_damping),
        default_text=f"{table[name]:g} {scale}")


def _switching_label(name: str):
    unit = "N" if name in FRICTION_LAWS else "N s/m"
    return lambda values, classical: f"{name}, C_HIGH {values['c_high']:.4g} {unit}, C_LOW {values['c_low']:.4g} {unit}"


for _name in SWITCHING_LAWS:
    register(Law(
        _name, _SWITCHING_SUMMARIES[_name],
        design=DesignFrom("controllers.groundhook", "design_switching", (("name", _name),)),
        parameters=(_gain(_name, "c_high", DEFAULT_HIGH), _gain(_name, "c_low", DEFAULT_LOW)), family="switching",
        source="OpenFAST ServoDyn StC (StrucCtrl.f90, StC_GroundHookDamp); Koo et al., J. Vib. Control 10 (2004)",
        label=_switching_label(_name), compare=(_name, {})))


# -- the skyhook (controllers.skyhook) -----------------------------------------------------------------------------

register(Law(
    "skyhook", "f = c_sky (xdot_1 + xdot_d) where that dissipates, else 0: a skyhook damper on the TMD mass's "
    "absolute velocity",
    design=DesignFrom("controllers.skyhook", "design_skyhook"),
    parameters=(LawParameter("c_sky", "N s/m", "skyhook damping on the TMD mass's absolute velocity",
                             default=lambda context: context.den_hartog_damping,
                             default_text="Den Hartog's c2 of the design bridge", maximum=1e9),),
    family="semi_active", source="Karnopp, Crosby & Harwood, J. Eng. Ind. 96(2), 619-626 (1974)", start="warm",
    label=lambda values, classical: f"skyhook, c_sky {values['c_sky']:.4g} N s/m", compare=("skyhook", {})))


# -- the clipped-optimal law (controllers.clipped_optimal) ---------------------------------------------------------

#: The defaults as multiples of the device's rated force F_r (so that they carry to a full-scale device and its
#: bridge; controllers.clipped_optimal's docstring, "The defaults").
REFERENCE_AMPLITUDE_RATIO = 25.0
MODEL_ERROR_RATIO = 1.0
DISTURBANCE_RATIO = 4.0

#: The law's parameters (controllers.clipped_optimal's docstring: the weights and the noise; the defaults' reasons).
CLIPPED_OPTIMAL_PARAMETERS = (
    LawParameter("reference_deck_amplitude", "m", "X_r: the deck amplitude whose energy k1 X_r^2 the LQR weighs as "
                 "much as the rated force squared (smaller: more force)",
                 default=lambda context: REFERENCE_AMPLITUDE_RATIO * context.rated_force / context.primary_stiffness,
                 default_text=f"{REFERENCE_AMPLITUDE_RATIO:g} F_r / k1 (1.52 mm on the nominal bridge)",
                 minimum=0.0, strict_minimum=True, maximum=10.0),
    LawParameter("model_error_force", "N", "rms of the unknown force on the deck the filter assumes besides the "
                 "disturbance", default=lambda context: MODEL_ERROR_RATIO * context.rated_force,
                 default_text=f"{MODEL_ERROR_RATIO:g} x the rated force", minimum=0.0, maximum=1e9),
    LawParameter("disturbance_force", "N", "rms of the disturbing force the filter assumes where it is not measured",
                 default=lambda context: DISTURBANCE_RATIO * context.rated_force,
                 default_text=f"{DISTURBANCE_RATIO:g} x the rated force", minimum=0.0, maximum=1e9),
    LawParameter("measurement_noise_floor", "m", "the least rms noise the filter assumes on the laser's x1 and the "
                 "LVDT's x_d", default=1e-6, minimum=0.0, strict_minimum=True, maximum=1.0),
)


def _clipped_optimal_label(values: dict, classical: bool) -> str:
    amplitude = values.get("reference_deck_amplitude")
    text = (f"{REFERENCE_AMPLITUDE_RATIO:g} F_r/k1" if amplitude is None else f"{1e3 * amplitude:.3g} mm")
    return f"clipped optimal, reference deck amplitude {text}"


register(Law(
    "clipped_optimal", "the LQR force f_c = -K x_hat of a steady-state Kalman filter's state (x1 and x_d measured, "
    "the damper and disturbing forces known), clipped by the damper; on/off current with the MR damper",
    design=DesignFrom("controllers.clipped_optimal", "design_law"), parameters=CLIPPED_OPTIMAL_PARAMETERS,
    family="semi_active", start="warm",
    compare=("clipped_optimal", {}), tracking="on_off",
    source="Dyke, Spencer, Sain & Carlson (1996), Smart Mater. Struct. 5 565-575",
    label=_clipped_optimal_label))
