"""Validation of the MuJoCo twin against the modal simplification (``twin validate``).

The default twin is the paper's 2-DOF (docs/model.md §8, ``TmdParameters.rotor_model = 'massless'``). Checked:

* for each bridge preset, the locked MR-STMD ('none') and the classical passive TMD (an oil damper 1.0 c2,
  continuous in time) against (a) the exact continuous closed form of the modal model, at every grid
  frequency and at the refined maxima, and (b) the modal model integrated by scipy (``ModalPlant``, exact
  propagation) with the same controller and damper objects;
* the emulated passive TMD (the damper asked for c2 xdot_d at every 1 kHz tick, held) against the closed
  form of that sampled-data system;
* C1, C2 and C3 (F0 = 2 N, damping gains 1 and 0.7, frequency from the zero crossings) against the paper's
  2-DOF with the same 1 kHz zero-order hold, integrated independently by scipy with the same controller
  and damper objects: at every grid frequency and on the maximum;
* an energy balance over a run;
* the prototype rotor option (``rotor_model = 'prototype'``) against the closed form of its own modal model
  (the cantilever's coupling to the deck included), and a sensitivity table of what the option changes
  (FRF maxima of the passive TMD, C1 and C2 at gain 0.7, and the tuning): reported, not a target.
"""

from __future__ import annotations

import math
import time
from dataclasses import replace
from pathlib import Path

import numpy as np
from scipy.optimize import minimize_scalar

from controllers import PassiveViscous, registry
from twin.plant.law_names import C1, C2, LOCKED, PASSIVE, PASSIVE_EMULATED
from twin.plant import modal
from twin.plant.dampers import IdealDamper
from twin.engine.jobs import FrfJob, available_workers, run_frf
from twin.outputs.files import atomic_directory, check_output_folder, package_versions, write_csv, write_json
from twin.plant.parameters import (BRIDGE_PRESETS, ParameterError, ShakerParameters, SimulationSettings, TmdParameters,
                             check_workers, default_frequency_range, den_hartog_damping, require_finite)
from twin.engine.processes import worker_pool
from twin.engine.simulation import TwinPlant
from twin.engine.batch import run_batch, supports
import mujoco

__all__ = ["TARGETS", "energy_balance", "exact_peaks", "run_validation", "rotor_sensitivity_closed_forms",
           "SEMI_ACTIVE_CASES", "semi_active_cases"]

TARGETS = {
    # classical passive TMD (all bridges): largest relative FRF error at any grid frequency, and at the maxima
    "passive_vs_closed_form": 0.003,
    "passive_vs_modal": 0.003,
    "passive_maximum": 0.003,
    # emulated passive TMD (nominal): against the closed form of the same sampled-data system (1 kHz hold)
    "emulated_passive_vs_sampled_closed_form": 0.005,
    "locked_resonance_frequency": 0.002,
    "locked_peak": 0.01,
    # C1-C3 (F0 = 2 N, gains 1 and 0.7) against the paper's 2-DOF with the 1 kHz hold (scipy modal model)
    "semi_active_vs_modal": 0.015,
    "semi_active_maximum_vs_modal": 0.005,
    "energy_balance": 0.005,
    # the prototype rotor: the twin against its own modal closed form (consistency of the option)
    "prototype_vs_closed_form": 0.003,
}


def semi_active_cases() -> tuple:
    """The semi-active cases of the validation: (law, damping gain) of every law of the paper (the registry's
    family 'paper', C1-C3) at gains 1 and 0.7 (F0 = 2 N). ``SEMI_ACTIVE_CASES`` is the same, looked up at each
    access."""
    return tuple((law, gain) for gain in (1.0, 0.7) for law in registry.names("paper"))


def __getattr__(name: str):
    if name == "SEMI_ACTIVE_CASES":
        return semi_active_cases()
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


def exact_peaks(function, low: float, high: float, samples: int = 4001) -> list[tuple[float, float]]:
    """Returns [(frequency, value)] of the interior maxima of ``function`` on [low, high], refined."""
    f = np.linspace(low, high, samples)
    values = function(f)
    peaks = []
    for i in range(1, samples - 1):
        if values[i] > values[i - 1] and values[i] >= values[i + 1]:
            res = minimize_scalar(lambda x: -function(np.array([x]))[0], bounds=(f[i - 1], f[i + 1]),
                                  method="bounded", options={"xatol": 1e-9})
            peaks.append((float(res.x), float(-res.fun)))
    return peaks


def energy_balance(frequency_hz: float = 3.0, duration: float = 20.0, force_amplitude: float = 100.0,
                   bridge_name: str = "nominal", tmd: TmdParameters = TmdParameters()) -> dict:
    """Runs the passive TMD from rest and returns the terms of the energy balance [J].

    Work of the disturbing force on the deck = energy dissipated by the deck's damping and by the
    damper + the work the end stops took (what their damping dissipated and what their buffers hold at the end;
    0 without contact) + change of the kinetic and potential energy of span and MR-STMD (MuJoCo's own energy,
    less the shaker armature's kinetic energy).
    """
    bridge = BRIDGE_PRESETS[bridge_name]
    plant = TwinPlant(bridge, tmd, ShakerParameters(), SimulationSettings(),
                      PassiveViscous(den_hartog_damping(tmd)), IdealDamper(), energy=True)
    rec = plant.run(frequency_hz, force_amplitude, duration)
    d, b = plant.data, plant.built
    h = plant.model.opt.timestep
    # Velocities at the start and the end of every step (the state after the last step closes them). The
    # kinetic energy changes over a step by F h (v_k + v_k+1) / 2 for a force F held over it, so the works
    # use the step-averaged velocity; the deck's damping force is -c1 v_k+1 (implicit in implicitfast).
    v1 = np.append(rec.deck_velocity, d.qvel[b.deck_dof])
    vd = np.append(rec.stroke_velocity, d.qvel[b.stroke_dof])
    v1_mean, vd_mean = 0.5 * (v1[:-1] + v1[1:]), 0.5 * (vd[:-1] + vd[1:])
    work_disturbing = float(np.sum(rec.disturbing_force * v1_mean) * h)
    dissipated_deck = float(np.sum(bridge.modal_damping * v1[1:] * v1_mean) * h)
    dissipated_damper = float(np.sum(rec.damper_force * vd_mean) * h)
    work_stops = float(np.sum(rec.stop_force * vd_mean) * h)
    mujoco.mj_forward(plant.model, d)
    shaker_mass = plant.shaker.shaking_mass
    armature_kinetic_final = 0.5 * shaker_mass * (d.qvel[b.deck_dof] + d.qvel[b.armature_dof]) ** 2
    armature_kinetic_initial = 0.5 * shaker_mass * (force_amplitude / (shaker_mass * 2 * math.pi * frequency_hz)) ** 2
    stored_final = float(d.energy[0] + d.energy[1] - armature_kinetic_final)
    stored_initial = float(rec.energy[0] - armature_kinetic_initial)  # zero: span and MR-STMD start at rest
    change = stored_final - stored_initial
    residual = work_disturbing - dissipated_deck - dissipated_damper - work_stops - change
    return {"frequency_hz": frequency_hz, "duration_s": duration, "work_disturbing_force_j": work_disturbing,
            "dissipated_deck_j": dissipated_deck, "dissipated_damper_j": dissipated_damper, "end_stops_work_j": work_stops,
            "stored_energy_change_j": change, "relative_error": abs(residual) / abs(work_disturbing)}


def rotor_sensitivity_closed_forms(bridge_name: str = "nominal") -> dict:
    """Returns what the rotor model changes in the passive TMD (1.0 c2, continuous), from the closed forms:
    the FRF's peaks, its maximum and the MR-STMD's own natural frequency (deck held) for the paper's 2-DOF
    (massless, the default), the prototype rotor with its coupling to the deck, the same rotor as a pure
    inerter (J/L^2 on the stroke, the coupling m_bar/2 left out: the twin's former default) and the
    prototype rotor not counted in m2."""
    bridge = BRIDGE_PRESETS[bridge_name]
    massless = TmdParameters()
    variants = {"massless": massless, "prototype": replace(massless, rotor_model="prototype"),
                "inerter": replace(massless, rotor_model="prototype", cantilever_mass=0.0),
                "prototype_not_in_m2": replace(massless, rotor_model="prototype", rotor_inertia_in_moving_mass=False)}
    c2 = den_hartog_damping(massless)
    low, high = default_frequency_range(bridge)
    rows = {}
    for label, tmd in variants.items():
        peaks = exact_peaks(lambda f, t=tmd: modal.amplitude_ratio(f, bridge, t, passive_damping=c2), low, high)
        rows[label] = {"tmd_natural_frequency_hz": tmd.natural_frequency, "passive_peaks": peaks,
                       "passive_max_amplitude_ratio": max(p[1] for p in peaks)}
    base = rows["massless"]
    for label, row in rows.items():
        row["max_ratio_change"] = row["passive_max_amplitude_ratio"] / base["passive_max_amplitude_ratio"] - 1
        row["frequency_change"] = row["tmd_natural_frequency_hz"] / base["tmd_natural_frequency_hz"] - 1
    rows["rotor_inertia_at_mass_kg"] = massless.rotor_inertia_at_mass
    rows["deck_coupling_mass_kg"] = variants["prototype"].deck_coupling_mass
    return rows


def _peak_inequality(result) -> tuple[float, str]:
    peaks = sorted(result.peaks, key=lambda p: p.frequency_hz)
    if len(peaks) != 2:
        return float("inf"), f"found {len(peaks)} peaks instead of 2"
    a, b = peaks[0].amplitude_ratio, peaks[1].amplitude_ratio
    return abs(a - b) / max(a, b), f"{a:.3f} at {peaks[0].frequency_hz:.3f} Hz, {b:.3f} at {peaks[1].frequency_hz:.3f} Hz"


def _frf_case(job: FrfJob):
    start = time.perf_counter()
    result = run_frf(job, engine="plant", progress=False)
    return result, time.perf_counter() - start


def _run_cases(jobs: dict, workers: int) -> dict:
    """Returns {key: (FrfResult, wall time [s])}: the MuJoCo twin's cases on the batch engine (one batch per
    SimulationSettings and rotor model; a case's own wall time is then NaN, the cases share the batch), the others
    (modal model) in ``workers`` processes, one after the other so that each has the cores."""
    # Every point starts from its predicted steady state (FrfJob.start = 'predicted'), so every twin case runs
    # on the batch engine, all points at once.
    batched = [k for k in jobs if supports(jobs[k])]
    # the longest first, so that the workers finish together: the paper's laws (C1-C3), whose modal reference steps
    # the controller objects tick by tick, before the locked and passive cases
    others = sorted((k for k in jobs if k not in batched),
                    key=lambda k: registry.get(jobs[k].controller).family != "paper")
    outcomes = {}
    if others:
        with worker_pool(workers) as pool:
            outcomes.update(zip(others, pool.map(_frf_case, [jobs[k] for k in others])))
    # one batch per SimulationSettings and rotor model (the prototype rotor's hinge is one more DOF: another
    # layout of the simulation's data, which one batch cannot mix)
    for layout in dict.fromkeys((jobs[k].settings, jobs[k].tmd.rotor_model) for k in batched):
        group = [k for k in batched if (jobs[k].settings, jobs[k].tmd.rotor_model) == layout]
        results = run_batch([jobs[k] for k in group], nthread=workers)
        outcomes.update((k, (r, float("nan"))) for k, r in zip(group, results))
    return outcomes


def run_validation(out: Path, df: float = 0.02, workers: int | None = None, bridges=tuple(BRIDGE_PRESETS),
                   verbose: bool = True, semi_active_df: float | None = None) -> bool:
    """Runs the validation, writes validation.json / validation.csv / validation.txt; returns True if
    every target is met.

    Args:
      df: grid step of the locked and passive cases [Hz].
      semi_active_df: grid step of the C1-C3 cases [Hz] (default max(df, 0.05); their scipy reference
        integrates the controller objects tick by tick, the validation's longest part).
    """
    df = require_finite("df", df, "Hz", minimum=0, maximum=0.2)
    workers = workers or available_workers()
    workers = check_workers(workers)
    for name in bridges:
        if name not in BRIDGE_PRESETS:
            raise ParameterError(f"bridge = {name!r} is unknown; allowed: {', '.join(BRIDGE_PRESETS)}")
    check_output_folder(out, "validate")  # before computing: a folder that holds a user's files is refused
    start = time.perf_counter()
    # The TMD designed for the nominal bridge on every bridge (the detuning the paper studies), asked for explicitly
    jobs = {(b, c, p): FrfJob(bridge=b, controller=c, plant=p, df=df, design_bridge="nominal")
            for b in bridges for c in (LOCKED, PASSIVE) for p in ("twin", "modal")}
    # The semi-active laws (F0 = 2 N, frequency from zero crossings) on a coarser grid: the twin and the paper's
    # 2-DOF with the same 1 kHz hold (scipy modal model) with the same controller and damper objects.
    semi_active_df = max(df, 0.05) if semi_active_df is None else require_finite(
        "semi_active_df", semi_active_df, "Hz", minimum=0, maximum=0.2)
    prototype = TmdParameters(rotor_model="prototype")
    cases = semi_active_cases()
    if "nominal" in bridges:
        jobs[("nominal", PASSIVE_EMULATED, "twin")] = FrfJob(controller=PASSIVE_EMULATED, df=df)
        for law, gain in cases:
            for plant in ("twin", "modal"):
                jobs[("nominal", f"{law} {gain:g}", plant)] = FrfJob(
                    controller=law, plant=plant, df=semi_active_df, damping_gain=gain, residual_force=2.0)
        # the prototype rotor option: its passive FRF (consistency) and the laws at gain 0.7 (sensitivity)
        jobs[("nominal", PASSIVE, "twin_prototype")] = FrfJob(controller=PASSIVE, df=df, tmd=prototype)
        for law in (C1, C2):
            jobs[("nominal", f"{law} 0.7", "twin_prototype")] = FrfJob(
                controller=law, df=semi_active_df, damping_gain=0.7, residual_force=2.0, tmd=prototype)
    outcomes = _run_cases(jobs, workers)

    rows, checks = [], []

    def check(name, value, target, detail):
        passed = bool(value <= target)
        checks.append({"check": name, "value": value, "target": target, "passed": passed, "detail": detail})

    tmd = TmdParameters()
    c2 = den_hartog_damping(tmd)
    for bridge_name in bridges:
        bridge = BRIDGE_PRESETS[bridge_name]
        for controller in (LOCKED, PASSIVE):
            twin, twin_wall = outcomes[(bridge_name, controller, "twin")]
            modal_result, _ = outcomes[(bridge_name, controller, "modal")]
            f = twin.column("frequency_hz")
            ratio = twin.column("amplitude_ratio")
            vs_modal = float(np.max(np.abs(ratio / modal_result.column("amplitude_ratio") - 1)))
            row = {"bridge": bridge_name, "controller": controller, "grid_points": len(f),
                   "twin_max_ratio": twin.maximum.amplitude_ratio, "twin_frequency_at_max_hz": twin.maximum.frequency_hz,
                   "max_error_vs_modal_integration": vs_modal, "twin_wall_time_s": twin_wall,
                   "steady_points": int(sum(p.steady for p in twin.points))}
            if controller == PASSIVE:
                def exact(x, b=bridge):
                    return modal.amplitude_ratio(x, b, tmd, passive_damping=c2)

                row["max_error_vs_closed_form"] = float(np.max(np.abs(ratio / exact(f) - 1)))
                peak_f, peak = max(exact_peaks(exact, f[0], f[-1]), key=lambda p: p[1])
                row.update(exact_max_ratio=peak, exact_frequency_at_max_hz=peak_f,
                           max_error=abs(twin.maximum.amplitude_ratio / peak - 1))
                check(f"{bridge_name} passive (classical): twin vs exact closed form", row["max_error_vs_closed_form"],
                      TARGETS["passive_vs_closed_form"], "largest relative FRF error over the grid (continuous damper)")
                check(f"{bridge_name} passive (classical): twin vs scipy modal model", vs_modal,
                      TARGETS["passive_vs_modal"], "largest relative FRF error over the grid")
                check(f"{bridge_name} passive (classical): refined maximum vs exact", row["max_error"],
                      TARGETS["passive_maximum"], f"twin {twin.maximum.amplitude_ratio:.4f} at "
                      f"{twin.maximum.frequency_hz:.4f} Hz, exact {peak:.4f} at {peak_f:.4f} Hz")
                if bridge_name == "nominal":
                    row["peaks"] = [(p.frequency_hz, p.amplitude_ratio) for p in twin.peaks]
                    row["exact_peaks"] = exact_peaks(exact, 2.8, 3.4, 601)
            else:
                exact_locked = modal.amplitude_ratio(f, bridge, tmd, locked=True)
                row["max_error_vs_closed_form"] = float(np.max(np.abs(ratio / exact_locked - 1)))
                (f_exact, peak_exact), = exact_peaks(lambda x: modal.amplitude_ratio(x, bridge, tmd, locked=True),
                                                     f[0], f[-1])
                frequency_error = abs(twin.maximum.frequency_hz / f_exact - 1)
                peak_error = abs(twin.maximum.amplitude_ratio / peak_exact - 1)
                row.update(exact_resonance_hz=f_exact, exact_peak_ratio=peak_exact,
                           resonance_frequency_error=frequency_error, peak_error=peak_error)
                check(f"{bridge_name} locked: resonance frequency", frequency_error, TARGETS["locked_resonance_frequency"],
                      f"twin {twin.maximum.frequency_hz:.4f} Hz, exact {f_exact:.4f} Hz")
                check(f"{bridge_name} locked: resonance peak", peak_error, TARGETS["locked_peak"],
                      f"twin {twin.maximum.amplitude_ratio:.2f}, exact {peak_exact:.2f}")
            rows.append(row)

    sensitivity = {}
    if "nominal" in bridges:
        bridge = BRIDGE_PRESETS["nominal"]
        emulated, _ = outcomes[("nominal", PASSIVE_EMULATED, "twin")]
        f = emulated.column("frequency_hz")
        sampled = modal.sampled_amplitude_ratio(f, bridge, tmd, passive_damping=c2, control_period=1e-3)
        error = float(np.max(np.abs(emulated.column("amplitude_ratio") / sampled - 1)))
        inequality, detail = _peak_inequality(emulated)
        rows.append({"bridge": "nominal", "controller": PASSIVE_EMULATED, "grid_points": len(f),
                     "twin_max_ratio": emulated.maximum.amplitude_ratio,
                     "twin_frequency_at_max_hz": emulated.maximum.frequency_hz, "max_error_vs_closed_form": error,
                     "max_error_vs_modal_integration": float("nan"), "peak_inequality": inequality,
                     "steady_points": int(sum(p.steady for p in emulated.points))})
        check("nominal passive (emulated at 1 kHz): twin vs sampled-data closed form", error,
              TARGETS["emulated_passive_vs_sampled_closed_form"],
              f"largest relative FRF error over the grid; peaks {detail} ({100 * inequality:.2f} % apart)")
        for law, gain in cases:
            twin, twin_wall = outcomes[("nominal", f"{law} {gain:g}", "twin")]
            modal_result, _ = outcomes[("nominal", f"{law} {gain:g}", "modal")]
            difference = float(np.max(np.abs(twin.column("amplitude_ratio") / modal_result.column("amplitude_ratio") - 1)))
            maximum = abs(twin.maximum.amplitude_ratio / modal_result.maximum.amplitude_ratio - 1)
            rows.append({"bridge": "nominal", "controller": f"{law} ({gain:g}, F0 2 N)", "grid_points": len(twin.points),
                         "twin_max_ratio": twin.maximum.amplitude_ratio,
                         "twin_frequency_at_max_hz": twin.maximum.frequency_hz, "max_error_vs_closed_form": float("nan"),
                         "max_error_vs_modal_integration": difference, "modal_max_ratio": modal_result.maximum.amplitude_ratio,
                         "max_error_vs_modal_maximum": maximum, "twin_wall_time_s": twin_wall,
                         "steady_points": int(sum(p.steady for p in twin.points))})
            check(f"nominal {law} (gain {gain:g}, F0 = 2 N): twin vs paper 2-DOF, 1 kHz hold", difference,
                  TARGETS["semi_active_vs_modal"], f"largest relative FRF difference, grid {semi_active_df:g} Hz")
            check(f"nominal {law} (gain {gain:g}, F0 = 2 N): maximum vs paper 2-DOF", maximum,
                  TARGETS["semi_active_maximum_vs_modal"], f"twin {twin.maximum.amplitude_ratio:.4f}, "
                  f"paper 2-DOF {modal_result.maximum.amplitude_ratio:.4f}")
        proto, _ = outcomes[("nominal", PASSIVE, "twin_prototype")]
        f = proto.column("frequency_hz")
        coupled = modal.amplitude_ratio(f, bridge, prototype, passive_damping=c2)
        error = float(np.max(np.abs(proto.column("amplitude_ratio") / coupled - 1)))
        check("nominal passive, prototype rotor: twin vs its modal closed form", error,
              TARGETS["prototype_vs_closed_form"], "largest relative FRF error over the grid (the cantilever's "
              "coupling to the deck included)")
        sensitivity = {"closed_forms": rotor_sensitivity_closed_forms(), "twin": {}}
        cases = {PASSIVE: (("nominal", PASSIVE, "twin"), ("nominal", PASSIVE, "twin_prototype"))}
        cases |= {f"{law} 0.7": (("nominal", f"{law} 0.7", "twin"), ("nominal", f"{law} 0.7", "twin_prototype"))
                  for law in (C1, C2)}
        for label, (base_key, option_key) in cases.items():
            base, option = outcomes[base_key][0].maximum, outcomes[option_key][0].maximum
            sensitivity["twin"][label] = {
                "massless_max": base.amplitude_ratio, "massless_frequency_hz": base.frequency_hz,
                "prototype_max": option.amplitude_ratio, "prototype_frequency_hz": option.frequency_hz,
                "max_change": option.amplitude_ratio / base.amplitude_ratio - 1,
                "frequency_change": option.frequency_hz / base.frequency_hz - 1}

    balance = energy_balance()
    check("energy balance (nominal emulated passive, 3.0 Hz, 20 s from rest)", balance["relative_error"],
          TARGETS["energy_balance"],
          f"work {balance['work_disturbing_force_j']:.4f} J = deck {balance['dissipated_deck_j']:.4f} + damper "
          f"{balance['dissipated_damper_j']:.4f} + stored {balance['stored_energy_change_j']:.4f}")
    ok = all(c["passed"] for c in checks)
    report = {"passed": ok, "targets": TARGETS, "checks": checks, "frf_cases": rows, "energy_balance": balance,
              "rotor_sensitivity": sensitivity, "grid_step_hz": df, "wall_time_s": time.perf_counter() - start,
              "versions": package_versions()}
    text = format_report(report)
    with atomic_directory(out, "validate") as staging:
        write_json(staging / "validation.json", report)
        write_csv(staging / "validation.csv", checks, ("check", "value", "target", "passed", "detail"))
        (staging / "validation.txt").write_text(text)
    if verbose:
        print(text, end="")
    return ok


def format_report(report: dict) -> str:
    """Returns the validation table as text."""
    lines = [f"{'check':66s} {'value':>10s} {'target':>8s}  result   detail"]
    for c in report["checks"]:
        lines.append(f"{c['check']:66s} {c['value']:10.2e} {c['target']:8.1e}  {'pass' if c['passed'] else 'FAIL':6s}   {c['detail']}")
    lines.append("")
    lines.append(f"{'bridge':8s} {'controller':20s} {'max X1k1/Fw':>11s} {'at Hz':>7s} {'err closed':>10s} "
                 f"{'err modal':>9s}")
    for r in report["frf_cases"]:
        lines.append(f"{r['bridge']:8s} {r['controller']:20s} {r['twin_max_ratio']:11.3f} {r['twin_frequency_at_max_hz']:7.4f} "
                     f"{r['max_error_vs_closed_form']:10.2e} {r['max_error_vs_modal_integration']:9.2e}")
    sensitivity = report.get("rotor_sensitivity") or {}
    if sensitivity:
        closed = sensitivity["closed_forms"]
        lines.append("")
        lines.append(f"rotor model (option, not a target): J/L^2 = {closed['rotor_inertia_at_mass_kg']:.3f} kg, "
                     f"cantilever coupling m_bar/2 = {closed['deck_coupling_mass_kg']:.3f} kg")
        lines.append(f"{'case':22s} {'massless max':>12s} {'at Hz':>7s} {'prototype max':>13s} {'at Hz':>7s} {'change':>8s}")
        for label, row in sensitivity["twin"].items():
            lines.append(f"{label + ' (twin)':22s} {row['massless_max']:12.4f} {row['massless_frequency_hz']:7.4f} "
                         f"{row['prototype_max']:13.4f} {row['prototype_frequency_hz']:7.4f} "
                         f"{100 * row['max_change']:+7.2f} %")
        lines.append("passive closed forms: " + "; ".join(
            f"{label} max {closed[label]['passive_max_amplitude_ratio']:.3f} ({100 * closed[label]['max_ratio_change']:+.2f} %), "
            f"MR-STMD {closed[label]['tmd_natural_frequency_hz']:.4f} Hz"
            for label in ("massless", "prototype", "inerter", "prototype_not_in_m2")))
    lines.append(f"{'ALL TARGETS MET' if report['passed'] else 'SOME TARGETS MISSED'} "
                 f"(grid step {report['grid_step_hz']} Hz, {report['wall_time_s']:.0f} s)")
    return "\n".join(lines) + "\n"
