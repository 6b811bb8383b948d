"""The MJCF files: they load, every element is named, and the compiled physics is the modal model's."""

import mujoco
import numpy as np
import pytest

from twin import modal
from twin.model import MODELS_DIR, SCENE_XML, SPAN_XML, build_model
from twin.parameters import BRIDGE_PRESETS, ROTOR_MODELS, ShakerParameters, SimulationSettings, TmdParameters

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
    assert (model.nq, model.nv, model.nu, model.neq, model.ntendon) == (4, 4, 2, 2, 4)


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


@pytest.mark.parametrize("rotor_model", ROTOR_MODELS)
@pytest.mark.parametrize("bridge_name", list(BRIDGE_PRESETS))
def test_compiled_mass_and_stiffness_equal_the_modal_model(bridge_name, rotor_model):
    """M and K of MuJoCo, reduced to (x1, x_d) (with the hinge through rotor_angle = x_d / L), equal the modal
    matrices: the reflected inertia J / L^2 on the stroke is the hinge's rotor seen through the cantilever."""
    bridge, tmd = BRIDGE_PRESETS[bridge_name], TmdParameters()
    built = build_model(bridge, tmd, ShakerParameters(), SimulationSettings(rotor_model=rotor_model))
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
    np.testing.assert_allclose(mass_reduced, mass_modal, rtol=1e-9)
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


def test_reflected_rotor_has_no_hinge_and_turns_the_torque_into_the_force_at_the_mass():
    """rotor_model 'reflected': no rotor joint and no coupling constraint; the rotor's inertia is the stroke's
    armature J / L^2 and a torque tau on the damper actuator is the generalized force tau / L on x_d (the
    virtual work tau d(x_d / L)), with the reaction -tau / L on the deck."""
    tmd = TmdParameters()
    built = build_model(BRIDGE_PRESETS["nominal"], tmd, ShakerParameters(), SimulationSettings())
    m = built.model
    assert (m.nq, m.nv, m.nu, m.neq, m.ntendon) == (3, 3, 2, 1, 4)  # the inactive stroke lock stays
    assert built.rotor_qpos is None and built.rotor_dof is None
    assert m.dof_armature[built.stroke_dof] == pytest.approx(tmd.rotor_inertia / tmd.lever_arm**2, rel=1e-12)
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


@pytest.mark.parametrize("controller", ["passive", "C2"])
def test_hinge_and_reflected_rotor_give_the_same_motion(controller):
    """The two rotor models differ only by the coupling equality's softness (solref 2 ms): 4 s of the
    closed loop from rest at 3.1 Hz (passive, and C2 with its clipped force) agree within 5e-5 of the
    largest stroke and deck displacement (measured: 0.6-0.8e-5 and 1.4-1.7e-5), and the hinge's rotor
    angle follows x_d / L within 1e-4 of the largest stroke (measured 5.7e-5 at the end)."""
    from twin.jobs import FrfJob, make_plant

    runs = {}
    for rotor_model in ROTOR_MODELS:
        job = FrfJob(controller=controller, damping_gain=0.7, residual_force=2.0,
                     settings=SimulationSettings(rotor_model=rotor_model))
        plant = make_plant(job)
        plant.reset()
        record = plant.run(3.1, job.force_amplitude, 4.0)
        runs[rotor_model] = record
        if rotor_model == "hinge":
            angle = plant.data.qpos[plant.built.rotor_qpos]
            stroke = plant.data.qpos[plant.built.stroke_qpos]
            assert abs(angle * job.tmd.lever_arm - stroke) < 1e-4 * np.max(np.abs(record.stroke))
    hinge, reflected = runs["hinge"], runs["reflected"]
    scale = np.max(np.abs(reflected.stroke))
    assert scale > 1e-3  # the mass moves by millimetres
    np.testing.assert_allclose(hinge.stroke, reflected.stroke, rtol=0, atol=5e-5 * scale)
    np.testing.assert_allclose(hinge.deck_displacement, reflected.deck_displacement, rtol=0,
                               atol=5e-5 * np.max(np.abs(reflected.deck_displacement)))
