"""The meshcat view: the scene follows the model, the replayed kinematics and the magnification are
exact, the force colour is monotone, and ``twin view`` leaves no server process behind."""

from __future__ import annotations

import os
import re
import signal
import subprocess
import sys
import urllib.request
from dataclasses import replace
from pathlib import Path

import mujoco
import numpy as np
import pytest

from twin.cli import main
from twin.plant.dampers import IdealDamper
from twin.plant.model import SCENE_XML, build_spec
from twin.plant.parameters import ShakerParameters, SimulationSettings, TmdParameters, bridge_preset
from twin.outputs.view import (DEFAULT_SCENARIO, HOT_COLOUR, CommandRecorder, Motion, build_scene, compile_scene, draw,
                       force_colour, frame_poses, scene_model, simulate_motion)

from _signals import terminal_sigint

ROOT = Path(__file__).resolve().parent.parent
PARAMETERS = (bridge_preset("nominal"), TmdParameters(), ShakerParameters(), SimulationSettings())


@pytest.fixture(scope="module")
def run():
    """Two seconds of the default scenario (C2, gain 0.7, 3 Hz) on the MuJoCo twin, frame by frame."""
    return simulate_motion(replace(DEFAULT_SCENARIO, duration=2.0))


@pytest.fixture(scope="module")
def model():
    return scene_model(*PARAMETERS)


def test_scene_has_a_shape_per_visible_geom_and_tendon_and_follows_a_model_change(model):
    scene = build_scene(model)
    geoms = [s for s in scene.shapes if s.source.startswith("geom ")]
    visible = [g for g in range(model.ngeom) if model.geom_group[g] <= 2]
    assert sorted(s.source for s in geoms) == sorted(f"geom {model.geom(g).name}" for g in visible)
    assert len({s.path for s in scene.shapes}) == len(scene.shapes)  # one meshcat node each
    # Every body that carries a geom is drawn (deck, rack, rotor, mass, shaker base and armature).
    assert {model.body(s.body).name for s in geoms} >= {"deck", "mr_stmd/rack", "mr_stmd/rotor", "mr_stmd/mass",
                                                        "shaker/base", "shaker/armature"}
    # The four springs are tendons between two sites each: one piece each.
    assert sorted(model.tendon(t).name for t, *_ in scene.tendon_pieces) == [f"mr_stmd/spring_{i}" for i in range(1, 5)]
    assert scene.cantilever_shape is not None and scene.rated_force == 40.0  # the model's rated_force numeric

    spec = build_spec(*PARAMETERS, path=SCENE_XML)
    spec.body("mr_stmd/mass").add_geom(name="sensor_box", type=mujoco.mjtGeom.mjGEOM_BOX, size=[0.02, 0.02, 0.02],
                                       group=2, contype=0, conaffinity=0)
    changed = build_scene(compile_scene(spec))
    added = [s for s in changed.shapes if s.source == "geom sensor_box"]
    assert len(changed.shapes) == len(scene.shapes) + 1 and added[0].size == (0.04, 0.04, 0.04)


def test_replayed_poses_equal_mujocos_own_kinematics_of_the_run(run, model):
    """With magnification 1 the replay through mj_kinematics on the scene model puts every body where
    the plant's own MjData has it after the run; the rotor, which has no hinge in the plant (rotor_model
    'reflected'), is turned by x_d / L, the rigid cantilever's angle."""
    motion, record, _ = run
    from twin.engine.factory import make_plant

    plant = make_plant(DEFAULT_SCENARIO.job)
    last = Motion(time=motion.time[-1:], qpos={k: v[-1:] for k, v in motion.qpos.items()},
                  damper_force=motion.damper_force[-1:])
    plant_joints = {plant.model.joint(j).name for j in range(plant.model.njnt)}
    assert "mr_stmd/rotor_angle" not in plant_joints
    for name, values in last.qpos.items():
        if name in plant_joints:
            plant.data.qpos[plant.model.joint(name).qposadr[0]] = values[0]
    mujoco.mj_kinematics(plant.model, plant.data)
    poses = frame_poses(model, last, 1.0)
    for body in ("deck", "mr_stmd/mass", "shaker/armature"):
        np.testing.assert_allclose(poses.body_pos[0, model.body(body).id], plant.data.body(body).xpos, atol=1e-12)
        np.testing.assert_allclose(poses.body_quat[0, model.body(body).id], plant.data.body(body).xquat, atol=1e-12)
    # The frames sample the physics-rate record: x1 and x_d at frame k are those at step 40 k.
    steps = int(round((motion.time[1] - motion.time[0]) / plant.model.opt.timestep))
    np.testing.assert_array_equal(motion.qpos["deck_vertical"][:-1], record.deck_displacement[::steps])
    np.testing.assert_array_equal(motion.qpos["mr_stmd/stroke"][:-1], record.stroke[::steps])
    # The rotor turns with the stroke through the rigid cantilever: angle = x_d / L about -y, at its hinge.
    lever = TmdParameters().lever_arm
    xd = motion.qpos["mr_stmd/stroke"]
    np.testing.assert_allclose(motion.qpos["mr_stmd/rotor_angle"], xd / lever, rtol=1e-15, atol=0)
    rotor = model.body("mr_stmd/rotor").id
    quat = poses.body_quat[0, rotor]
    assert 2 * np.arctan2(-quat[2], quat[0]) == pytest.approx(xd[-1] / lever, rel=1e-9)
    rotor_in_plant = plant.data.body("mr_stmd/rotor")
    np.testing.assert_allclose(poses.body_pos[0, rotor], rotor_in_plant.xpos, atol=1e-12)


@pytest.mark.parametrize("magnification", [0.5, 1.0, 7.5, 20.0])
def test_magnification_scales_every_displacement_exactly(run, model, magnification):
    motion = run[0]
    rest = frame_poses(model, Motion(motion.time[:1], {}, motion.damper_force[:1]), 1.0)
    poses = frame_poses(model, motion, magnification)
    deck, mass, armature = (model.body(n).id for n in ("deck", "mr_stmd/mass", "shaker/armature"))
    x1, xd, ya = motion.qpos["deck_vertical"], motion.qpos["mr_stmd/stroke"], motion.qpos["shaker/armature_stroke"]
    assert np.max(np.abs(xd)) > 1e-3  # the run does move
    np.testing.assert_allclose(poses.body_pos[:, deck, 2] - rest.body_pos[0, deck, 2], magnification * x1, atol=1e-12)
    # The mass slides on the rack, which rides on the deck: its height is x1 + x_d, magnified.
    np.testing.assert_allclose(poses.body_pos[:, mass, 2] - rest.body_pos[0, mass, 2], magnification * (x1 + xd),
                               atol=1e-12)
    np.testing.assert_allclose(poses.body_pos[:, armature, 2] - rest.body_pos[0, armature, 2],
                               magnification * (x1 + ya), atol=1e-12)
    # Horizontal positions do not move; the rotor turns by the magnified angle about -y.
    at_rest = np.broadcast_to(rest.body_pos[0, mass, :2], (len(x1), 2))
    np.testing.assert_allclose(poses.body_pos[:, mass, :2], at_rest, atol=1e-12)
    rotor = model.body("mr_stmd/rotor").id
    angle = 2 * np.arctan2(-poses.body_quat[:, rotor, 2], poses.body_quat[:, rotor, 0])
    np.testing.assert_allclose(angle, magnification * motion.qpos["mr_stmd/rotor_angle"], atol=1e-12)


def test_force_colour_is_monotone_symmetric_and_saturates_at_the_rated_force():
    base = (0.7, 0.7, 0.75)
    force = np.linspace(0, 60, 601)
    colour = force_colour(force, 40.0, base)
    distance = np.linalg.norm(colour - np.array(base), axis=1)
    assert np.all(np.diff(distance) >= 0) and np.all(np.diff(colour[:, 0]) >= 0)
    np.testing.assert_allclose(colour[0], base)
    np.testing.assert_allclose(colour[force >= 40], np.broadcast_to(HOT_COLOUR, colour[force >= 40].shape))
    np.testing.assert_allclose(force_colour(-force, 40.0, base), colour)


def test_actual_force_is_the_clipped_desired_force_at_every_tick(run):
    """The logged commands line up with the record: f_act is the ideal damper (7)-(8) of f_des."""
    _, record, commands = run
    damper = IdealDamper(residual_force=DEFAULT_SCENARIO.residual_force)
    # f_act of step k is computed from f_des and the stroke velocity of that same step.
    expected = [damper.force(c, x, v) for c, x, v in zip(commands.command, record.stroke, record.stroke_velocity)]
    np.testing.assert_array_equal(record.damper_force, expected)
    np.testing.assert_array_equal(commands.time, record.time)


def test_animation_has_a_track_per_moving_body_and_tendon_and_loops(run, model):
    scene = build_scene(model)
    recorder = CommandRecorder()
    import meshcat
    import umsgpack

    draw(meshcat.Visualizer(window=recorder), scene, run[0])
    commands = [umsgpack.unpackb(c) for c in recorder.commands]
    objects = [c["path"] for c in commands if c["type"] == "set_object"]
    assert len(objects) == len(scene.shapes) + 2  # + the arrow's shaft and head
    animation = [c for c in commands if c["type"] == "set_animation"]
    assert len(animation) == 1 and commands[-1] is animation[0] and animation[0]["options"]["repetitions"] == np.inf
    tracks = {a["path"]: [t["name"] for t in a["clip"]["tracks"]] for a in animation[0]["animations"]}
    assert len(next(iter(animation[0]["animations"]))["clip"]["tracks"][0]["keys"]) == len(run[0].time)
    for body in ("deck", "mr_stmd.rotor", "mr_stmd.mass", "shaker.armature"):
        assert tracks[f"/meshcat/twin/bodies/{body}"] == [".position", ".quaternion"]
    for spring in range(1, 5):
        assert ".scale" in tracks[f"/meshcat/twin/tendons/mr_stmd.spring_{spring}/piece_0"]
    assert tracks["/meshcat/twin/bodies/mr_stmd.rotor/mr_stmd.cantilever/<object>"] == [".material.color"]


def test_bad_input_exits_2_with_one_line_and_writes_nothing(tmp_path, capsys):
    page = tmp_path / "view.html"
    assert main(["view", "--html", str(page), "--magnification", "-1"]) == 2
    assert main(["view", "no_such_scenario", "--html", str(page)]) == 2
    assert main(["view", "--html", str(page), "--duration", "nan"]) == 2
    lines = capsys.readouterr().err.strip().splitlines()
    assert len(lines) == 3 and "magnification" in lines[0] and "no_such_scenario" in lines[1] and "duration" in lines[2]
    assert list(tmp_path.iterdir()) == []


def test_a_scenario_file_is_viewed_with_its_own_excitation(tmp_path):
    """A built-in scenario (free decay of the bridge from x1 = 10 mm, MR-STMD locked) runs through
    ``twin.plant.scenarios``: the animation starts at the scenario's initial deck displacement and decays,
    which the harmonic default never does."""
    from twin.outputs.view import FileScenario, resolve_scenario

    scenario = resolve_scenario("free_decay_locked")
    assert isinstance(scenario, FileScenario)
    motion, record, _ = simulate_motion(replace(scenario, duration=1.0))
    x1 = motion.qpos["deck_vertical"]
    x10 = scenario.scenario.excitation["initial_displacement_m"]
    assert x1[0] == pytest.approx(x10, rel=1e-12)
    assert np.abs(x1[-13:]).max() < np.abs(x1[:13]).max()  # the last half second below the first
    assert np.all(record.disturbing_force == 0.0)
    page = tmp_path / "decay.html"
    assert main(["view", "free_decay_locked", "--duration", "0.5", "--html", str(page)]) == 0
    assert page.stat().st_size > 0 and [p.name for p in tmp_path.iterdir()] == ["decay.html"]


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    return True


def test_live_view_serves_then_stops_its_server_leaving_no_orphan():
    """Ctrl-C (SIGINT) and SIGTERM both end ``twin view`` with its meshcat server gone (meshcat alone
    leaves an orphan server on SIGTERM). The two runs go side by side to save time."""
    env = dict(os.environ, PYTHONPATH=str(ROOT), MUJOCO_GL="disable")
    runs = {stop: subprocess.Popen([sys.executable, "-m", "twin", "view", "--duration", "0.5"], cwd=ROOT, env=env,
                                   preexec_fn=terminal_sigint,
                                   stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
            for stop in (signal.SIGINT, signal.SIGTERM)}
    servers = {}
    try:
        for stop, process in runs.items():
            line = process.stdout.readline()
            found = re.search(r"open (\S+) .*meshcat server pid (\d+)", line)
            assert found, line + process.stderr.read()
            url, server = found.group(1), int(found.group(2))
            servers[stop] = url, server
            with urllib.request.urlopen(url, timeout=10) as response:
                assert response.status == 200 and b"meshcat" in response.read().lower()
            assert _alive(server)
            process.send_signal(stop)
        for stop, process in runs.items():  # Ctrl-C is the way to stop it: 0; SIGTERM: 128 + 15
            assert process.wait(timeout=20) == (0 if stop == signal.SIGINT else 143), process.stderr.read()
    finally:
        for process in runs.values():
            if process.poll() is None:
                process.kill()
                process.wait()
    for stop, (url, server) in servers.items():
        assert not _alive(server), f"the meshcat server outlived twin view after {stop.name}"
        with pytest.raises(OSError):
            urllib.request.urlopen(url, timeout=2)
