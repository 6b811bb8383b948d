"""Rendering: dm_control's physics.render on the twin's model, the pixels wrapper and twin view --video.

Offscreen OpenGL is chosen when MuJoCo is imported, and the suite imports it with MUJOCO_GL=disable
(tests/conftest.py), so each check runs in a subprocess with MUJOCO_GL=egl (skipped where EGL is missing).
"""

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parent.parent
ENV = dict(os.environ, PYTHONPATH=str(ROOT), MUJOCO_GL="egl", PYOPENGL_PLATFORM="egl")

RENDER = r"""
import json, numpy as np, mujoco
from dm_control.suite.wrappers import pixels
from twin.plant import names
from twin.env import load, policies

env = load("harmonic", seed=0, frequency_hz=3.125, control_decimation=10, episode_duration=6.0)
physics = env.physics
policy = policies.passive(env)
step = env.reset()
for _ in range(300):  # 3 s: the MR-STMD swings at about a centimetre
    step = env.step(policy(step))
sign = np.sign(physics.stroke_velocity())
while np.sign(physics.stroke_velocity()) == sign:  # on to a turning point of the stroke
    step = env.step(policy(step))
mass = physics.model.geom(names.MASS_GEOM).id

def frame():
    image = physics.render(480, 640, camera_id=names.MR_STMD_CAMERA)
    ids = physics.render(480, 640, camera_id=names.MR_STMD_CAMERA, segmentation=True)
    hit = (ids[..., 0] == mass) & (ids[..., 1] == int(mujoco.mjtObj.mjOBJ_GEOM))
    rows = np.nonzero(hit)[0]
    return image, int(hit.sum()), float(rows.mean()) if rows.size else float("nan"), physics.stroke()

a, pixels_a, row_a, stroke_a = frame()
for _ in range(16):  # half a period at 3.125 Hz
    step = env.step(policy(step))
b, pixels_b, row_b, stroke_b = frame()
side = physics.render(240, 320, camera_id=names.SPAN_CAMERA, segmentation=True)
deck = physics.model.geom("deck_slab").id
wrapped = pixels.Wrapper(load("harmonic", seed=0, episode_duration=0.05),
                         render_kwargs=dict(height=84, width=84, camera_id=names.MR_STMD_CAMERA))
first = wrapped.reset()
later = wrapped.step(np.zeros(1))
print(json.dumps(dict(
    shape=list(a.shape), dtype=str(a.dtype), mean_difference=float(np.abs(a.astype(float) - b).mean()),
    pixels_a=pixels_a, pixels_b=pixels_b, row_a=row_a, row_b=row_b, stroke_a=stroke_a, stroke_b=stroke_b,
    deck_pixels_side=int(((side[..., 0] == deck) & (side[..., 1] == int(mujoco.mjtObj.mjOBJ_GEOM))).sum()),
    pixels_spec=list(wrapped.observation_spec()["pixels"].shape), pixels_shape=list(first.observation["pixels"].shape),
    pixels_keys=list(later.observation), later_reward=later.reward)))
"""


def _run(code, *args, cwd=None):
    result = subprocess.run([sys.executable, *args] if not code else [sys.executable, "-c", code], cwd=cwd,
                            capture_output=True, text=True, env=ENV, timeout=600)
    if result.returncode != 0 and ("EGL" in result.stderr or "GLContext" in result.stderr):
        pytest.skip(f"no EGL offscreen rendering here: {result.stderr.strip().splitlines()[-1]}")
    return result


def test_render_shows_the_mr_stmd_move_and_the_pixels_wrapper_works():
    """Two close-up frames half a period apart differ, and the MR-STMD's mass is in view in both (its
    block's pixels in the segmentation); the block's image moves the way the stroke does (up when x_d
    grows: image rows count down). The side camera sees the deck; the pixels wrapper adds its frames."""
    result = _run(RENDER)
    assert result.returncode == 0, result.stderr
    out = json.loads(result.stdout.strip().splitlines()[-1])
    assert out["shape"] == [480, 640, 3] and out["dtype"] == "uint8"
    assert out["mean_difference"] > 0
    assert out["pixels_a"] > 1000 and out["pixels_b"] > 1000
    assert abs(out["stroke_b"] - out["stroke_a"]) > 5e-3  # about 2 X_d
    assert np.sign(out["row_a"] - out["row_b"]) == np.sign(out["stroke_b"] - out["stroke_a"])
    assert out["deck_pixels_side"] > 500
    assert out["pixels_spec"] == out["pixels_shape"] == [84, 84, 3]
    assert out["pixels_keys"] == ["pixels"] and out["later_reward"] <= 0


def test_view_video_writes_a_gif_clip_and_keeps_other_files(tmp_path, capsys):
    """twin view --video FILE.gif writes one frame per 40 ms of the run (plus the rest frame), replaces its
    own earlier clip, refuses a user's file and another suffix (exit 2, nothing written). The refusals are
    decided before anything is simulated or rendered (twin.outputs.video.check_video_path), so they run in this
    process (twin.cli.main), sparing two interpreter starts."""
    from PIL import Image

    from twin.cli import main

    clip = tmp_path / "run.gif"
    args = ("-m", "twin", "view", "--video", str(clip), "--duration", "0.4")
    result = _run(None, *args, cwd=tmp_path)
    assert result.returncode == 0, result.stderr
    with Image.open(clip) as image:
        assert image.size == (640, 480) and image.n_frames == 11
        frames = []
        for k in (0, image.n_frames - 1):
            image.seek(k)
            frames.append(np.asarray(image.convert("RGB"), dtype=float))
    assert np.abs(frames[0] - frames[1]).mean() > 0  # the twin moved
    # its own clip is replaced: by a 0.1 s run's, 1 + 2 frames (a shorter run than the first, so the frames
    # counted are the new clip's)
    assert _run(None, *args[:-1], "0.1", cwd=tmp_path).returncode == 0
    with Image.open(clip) as image:
        assert image.size == (640, 480) and image.n_frames == 3
    user = tmp_path / "user.gif"
    user.write_bytes(b"GIF89a not ours")
    capsys.readouterr()
    assert main(["view", "--video", str(user), "--duration", "0.1"]) == 2
    refused = capsys.readouterr().err
    assert "did not write" in refused and refused.count("\n") == 1 and user.read_bytes() == b"GIF89a not ours"
    assert main(["view", "--video", str(tmp_path / "run.avi")]) == 2
    wrong = capsys.readouterr().err
    assert "allowed: .mp4, .gif" in wrong and wrong.count("\n") == 1
    assert sorted(p.name for p in tmp_path.iterdir()) == ["run.gif", "user.gif"]


def test_the_cameras_change_no_simulated_number():
    """The cameras and the headlight are drawing only: the twin with them removed from the compiled model
    steps to the same numbers, bit for bit (a C2 run through the MR-STMD's travel of motion)."""
    import mujoco

    from controllers import c2
    from twin.plant import model as twin_model
    from twin.plant import names
    from twin.plant.dampers import IdealDamper
    from twin.plant.parameters import BRIDGE_PRESETS, ShakerParameters, SimulationSettings, TmdParameters
    from twin.engine.simulation import TwinPlant

    bridge, tmd = BRIDGE_PRESETS["nominal"], TmdParameters()

    def controller():
        return c2(damping_gain=0.7, primary_stiffness=bridge.modal_stiffness,
                  nominal_mass_ratio=tmd.moving_mass / bridge.modal_mass,
                  bridge_angular_frequency=bridge.angular_frequency, tmd_mass=tmd.moving_mass,
                  spring_stiffness=tmd.spring_stiffness, residual_force=2.0)

    def record(without_cameras):
        original = twin_model.build_spec

        def build_spec(*args, **kwargs):
            spec = original(*args, **kwargs)
            if without_cameras:
                for camera in names.CAMERAS:
                    spec.delete(spec.camera(camera))
            return spec

        twin_model.build_spec = build_spec
        try:
            plant = TwinPlant(bridge, tmd, ShakerParameters(), SimulationSettings(), controller(), IdealDamper(2.0))
        finally:
            twin_model.build_spec = original
        assert (plant.model.ncam == 0) == without_cameras
        return plant.run(3.0, 230.0, 2.0)

    with_cameras, without = record(False), record(True)
    for name in ("deck_displacement", "stroke", "damper_force", "disturbing_force"):
        assert np.array_equal(getattr(with_cameras, name), getattr(without, name))
    assert np.abs(with_cameras.stroke).max() > 1e-3


def test_view_video_writes_an_mp4_with_imageio_ffmpeg(tmp_path):
    """The .mp4 writer (the optional extra 'video'): an H.264 file of the clip, marked as this tool's."""
    pytest.importorskip("imageio_ffmpeg", reason="the optional extra 'video' (imageio-ffmpeg) is not installed")
    clip = tmp_path / "run.mp4"
    result = _run(None, "-m", "twin", "view", "--video", str(clip), "--duration", "0.2", cwd=tmp_path)
    assert result.returncode == 0, result.stderr
    head = clip.read_bytes()[:4096]
    assert head[4:8] == b"ftyp" and b"mr-stmd-twin view --video" in head
    import imageio_ffmpeg

    reader = imageio_ffmpeg.read_frames(str(clip))
    meta = next(reader)
    assert tuple(meta["size"]) == (640, 480)
    assert sum(1 for _ in reader) == 6  # the rest frame and one per 40 ms
