"""The MJCF files: they load, every element is named, and the compiled physics is the modal model's."""

import mujoco
import numpy as np
import pytest

from twin.plant import modal
from twin.plant.model import MODELS_DIR, SCENE_XML, SPAN_XML, build_model
from twin.plant.parameters import BRIDGE_PRESETS, ROTOR_MODELS, ShakerParameters, SimulationSettings, TmdParameters

MJCF_FILES = sorted(MODELS_DIR.glob("*.xml"))


@pytest.mark.parametrize("path", MJCF_FILES, ids=lambda p: p.name)
def test_every_mjcf_file_loads_and_steps_without_warnings(path):
    model = mujoco.MjModel.from_xml_path(str(path))
    data = mujoco.MjData(model)
    rng = np.random.default_rng(0)
    for _ in range(200):
        data.ctrl[:] = rng.uniform(-1, 1, model.nu)
        mujoco.mj_step(model, data)
    assert all(w.number == 0 for w in data.warning)


def test_model_folder_has_readme_changelog_and_scene():
    for name in ("README.md", "CHANGELOG.md", "scene.xml", "empa_span.xml", "mr_stmd.xml", "shaker.xml"):
        assert (MODELS_DIR / name).is_file(), name


def test_every_component_is_named():
    model = mujoco.MjModel.from_xml_path(str(SCENE_XML))
    kinds = {"joint": model.njnt, "actuator": model.nu, "sensor": model.nsensor, "tendon": model.ntendon,
             "equality": model.neq, "geom": model.ngeom, "site": model.nsite}
    for kind, count in kinds.items():
        for i in range(count):
            assert getattr(model, kind)(i).name, f"unnamed {kind} {i}"
    for i in range(1, model.nbody):
        assert model.body(i).name, f"unnamed body {i}"


def test_object_counts_are_pinned():
    model = mujoco.MjModel.from_xml_path(str(SPAN_XML))
    # deck x1, rotor angle, stroke x_d, shaker armature; damper torque and shaker drive; coupling and lock
    assert (model.nq, model.nv, model.nu, model.neq, model.ntendon) == (4, 4, 2, 2, 4)  # the files as they are


def test_scene_repeats_the_physics_options_of_the_span():
    span = mujoco.MjModel.from_xml_path(str(SPAN_XML))
    scene = mujoco.MjModel.from_xml_path(str(SCENE_XML))
    for field in ("timestep", "integrator", "gravity", "disableflags", "enableflags"):
        assert np.all(getattr(span.opt, field) == getattr(scene.opt, field)), field
    assert span.opt.integrator == mujoco.mjtIntegrator.mjINT_IMPLICITFAST
    assert np.all(span.opt.gravity == 0)


def test_xml_nominal_values_match_the_python_presets():
    """The XML's numbers are only defaults, but they should not contradict parameters.py."""
    bridge, tmd = BRIDGE_PRESETS["nominal"], TmdParameters()
    model = mujoco.MjModel.from_xml_path(str(SPAN_XML))
    deck = model.joint("deck_vertical")
    assert deck.stiffness[0] == pytest.approx(bridge.modal_stiffness, rel=1e-4)
    assert model.dof_damping[deck.dofadr[0]] == pytest.approx(bridge.modal_damping, rel=1e-3)
    assert model.tendon_stiffness.sum() == pytest.approx(tmd.spring_stiffness, rel=1e-6)
    assert model.eq("mr_stmd/cantilever_coupling").data[1] == pytest.approx(1 / tmd.lever_arm, rel=1e-5)
    assert model.numeric("mr_stmd/rated_torque").data[0] / model.numeric("mr_stmd/rated_force").data[0] == \
        pytest.approx(tmd.lever_arm)


def _analytic_mass(bridge, tmd):
    """The mass matrix in (x1, x_d) from the kinetic energy, written out independently of twin.plant.modal.

    massless (the paper's 2-DOF, docs/model.md §8): T = m1 x1'^2 / 2 + m2 (x1' + x_d')^2 / 2.
    prototype: the block m_b = m2 - J/L^2 on x1 + x_d; the rotor body (mass M_r, centre at c = m_bar L/(2 M_r)
    along the bar, inertia I_c about it, J = I_c + M_r c^2 about the hinge) rides on the deck and turns by
    theta = x_d / L, its centre moving by x1 + c theta: T_rotor = M_r (x1' + c x_d'/L)^2 / 2 + I_c (x_d'/L)^2 / 2,
    so M_12 gains M_r c / L = m_bar / 2 and M_22 gains J / L^2 (m1 includes M_r, which rides on the deck).
    """
    m1, m2, L = bridge.modal_mass, tmd.moving_mass, tmd.lever_arm
    if tmd.rotor_model == "massless":
        return np.array([[m1 + m2, m2], [m2, m2]])
    block = m2 - tmd.rotor_inertia / L**2
    return np.array([[m1 + block, block + tmd.cantilever_mass / 2],
                     [block + tmd.cantilever_mass / 2, block + tmd.rotor_inertia / L**2]])


@pytest.mark.parametrize("rotor_model", ROTOR_MODELS)
@pytest.mark.parametrize("bridge_name", list(BRIDGE_PRESETS))
def test_compiled_mass_and_stiffness_equal_the_modal_model(bridge_name, rotor_model):
    """M and K of MuJoCo, reduced to (x1, x_d) (for the prototype rotor with its hinge through rotor_angle =
    x_d / L), equal the analytic matrices from the kinetic energy (the cantilever's coupling m_bar / 2 to the
    deck included) and the modal model's."""
    bridge, tmd = BRIDGE_PRESETS[bridge_name], TmdParameters(rotor_model=rotor_model)
    built = build_model(bridge, tmd, ShakerParameters(), SimulationSettings())
    m, d = built.model, mujoco.MjData(built.model)
    mujoco.mj_forward(m, d)
    full = _full_mass(m, d)
    # q_full = T q_reduced for q_reduced = (x1, x_d), with the shaker armature fixed.
    t = np.zeros((m.nv, 2))
    t[built.deck_dof, 0] = 1
    t[built.stroke_dof, 1] = 1
    if built.rotor_dof is not None:
        t[built.rotor_dof, 1] = 1 / tmd.lever_arm
    mass_reduced = t.T @ full @ t
    # the shaker armature rides on the deck: remove its share to compare with the modal model
    mass_reduced[0, 0] -= ShakerParameters().shaking_mass
    mass_modal, _, stiffness_modal = modal.modal_matrices(bridge, tmd)
    np.testing.assert_allclose(mass_reduced, _analytic_mass(bridge, tmd), rtol=1e-9)
    np.testing.assert_allclose(mass_modal, _analytic_mass(bridge, tmd), rtol=1e-12)
    if rotor_model == "prototype":  # the bar's coupling is there (it is what the former inerter model missed)
        assert mass_reduced[0, 1] - mass_reduced[1, 1] + tmd.rotor_inertia_at_mass == pytest.approx(
            tmd.cantilever_mass / 2, rel=1e-9)
    # stiffness by finite differences of the passive forces (joint spring + four tendon springs)
    stiffness = np.zeros((2, 2))
    for j, dof in enumerate((built.deck_qpos, built.stroke_qpos)):
        d.qpos[:] = 0
        d.qpos[dof] = 1e-6
        if dof == built.stroke_qpos and built.rotor_qpos is not None:
            d.qpos[built.rotor_qpos] = 1e-6 / tmd.lever_arm
        mujoco.mj_forward(m, d)
        stiffness[:, j] = -(t.T @ d.qfrc_passive) / 1e-6
    np.testing.assert_allclose(stiffness, stiffness_modal, rtol=1e-6, atol=1e-6 * stiffness_modal.max())


def test_massless_rotor_has_no_hinge_and_turns_the_torque_into_the_force_at_the_mass():
    """rotor_model 'massless' (the default, the paper's 2-DOF): no rotor joint, no coupling constraint, no
    inertia on the stroke; a torque tau on the damper actuator is the generalized force tau / L on x_d (the
    virtual work tau d(x_d / L)), with the reaction -tau / L on the deck."""
    tmd = TmdParameters()
    assert tmd.rotor_model == "massless" and tmd.block_mass == tmd.moving_mass == tmd.effective_mass
    built = build_model(BRIDGE_PRESETS["nominal"], tmd, ShakerParameters(), SimulationSettings())
    m = built.model
    assert (m.nq, m.nv, m.nu, m.neq, m.ntendon) == (3, 3, 2, 1, 4)  # the inactive stroke lock stays
    assert built.rotor_qpos is None and built.rotor_dof is None
    assert m.dof_armature[built.stroke_dof] == 0.0
    d = mujoco.MjData(m)
    torque = 45.0  # N m, the rated torque
    d.ctrl[built.damper_actuator] = torque
    mujoco.mj_forward(m, d)
    assert d.qfrc_actuator[built.stroke_dof] == pytest.approx(torque / tmd.lever_arm, rel=1e-12)
    # the stroke is relative to the deck: the force on the mass pushes the deck the other way
    expected = np.linalg.solve(_full_mass(m, d), d.qfrc_actuator)
    np.testing.assert_allclose(d.qacc, expected, rtol=1e-10, atol=1e-14)
    assert d.qacc[built.deck_dof] < 0 < d.qacc[built.stroke_dof]


def _full_mass(m, d):
    full = np.zeros((m.nv, m.nv))
    mujoco.mj_fullM(m, d, full)
    return full


def test_prototype_rotor_follows_the_cantilever_and_its_frf_is_the_coupled_modal_models():
    """The prototype rotor on its hinge: the rotor angle follows x_d / L (the hardened coupling equality)
    and the twin's FRF points equal the closed form of the modal model with the coupling (the classical
    passive TMD, 1.0 c2, continuous) within 0.3 %, where leaving the coupling out (an inerter) or the rotor
    (the 2-DOF) differs by more."""
    from dataclasses import replace

    from twin.engine.stepped_sine import SteadyStateCriterion, predicted_point
    from twin.engine.jobs import FrfJob
    from twin.engine.factory import make_plant
    from twin.plant.parameters import den_hartog_damping

    tmd = TmdParameters(rotor_model="prototype")
    job = FrfJob(tmd=tmd)
    plant = make_plant(job)
    bridge = job.bridge_parameters
    c2 = den_hartog_damping(tmd)
    inerter = replace(tmd, cantilever_mass=0.0)  # J/L^2 on the stroke, no coupling to the deck
    for frequency in (2.95, 3.28):
        point, _ = predicted_point(plant, frequency, job.force_amplitude, SteadyStateCriterion(), bridge.modal_stiffness)
        coupled = modal.amplitude_ratio(frequency, bridge, tmd, passive_damping=c2)
        assert point.amplitude_ratio == pytest.approx(coupled, rel=3e-3)
        for other in (inerter, TmdParameters()):
            assert abs(modal.amplitude_ratio(frequency, bridge, other, passive_damping=c2) / coupled - 1) > 5e-3
        angle, stroke = plant.data.qpos[plant.built.rotor_qpos], plant.data.qpos[plant.built.stroke_qpos]
        assert abs(angle * tmd.lever_arm - stroke) < 1e-4 * point.stroke_amplitude_m
