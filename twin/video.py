"""``twin view --video FILE.mp4|.gif``: a rendered clip of a run, drawn offscreen by MuJoCo.

The run is :func:`twin.view.simulate_motion`'s (the scenario on the MuJoCo twin, one frame every 40 ms at
25 frames/s); each frame sets the joints of the compiled ``models/scene.xml`` (ground, abutments, light)
to the recorded coordinates, magnified as in the meshcat view (``qpos0 + magnification (q - qpos0)``),
and renders it with ``mujoco.Renderer`` from a named camera (default ``mr_stmd_closeup``, which rides
with the deck; ``span_side`` and ``overview`` show the span).

Writers, chosen to keep the dependencies lean: GIF with Pillow (already installed with matplotlib);
MP4 (H.264) with ``imageio-ffmpeg``, whose wheel ships an ffmpeg binary: the optional extra
``pip install 'mr-stmd-twin[video]'``. Rendering needs an offscreen OpenGL backend chosen before MuJoCo
is imported: ``MUJOCO_GL=egl`` (no display needed) or ``osmesa``.
"""

from __future__ import annotations

import os
import tempfile
from pathlib import Path

import mujoco
import numpy as np

from twin import names
from twin.outputs import check_output_file
from twin.parameters import ParameterError, require_finite

__all__ = ["VIDEO_SUFFIXES", "VIDEO_MARKER", "check_video_path", "render_frames", "write_video"]

VIDEO_SUFFIXES = (".mp4", ".gif")
#: Written into every clip's metadata (GIF comment, MP4 comment): only such a file is replaced by a later run.
VIDEO_MARKER = "mr-stmd-twin view --video"
#: Frame size [pixels] (the model's default offscreen buffer is 640 x 480).
WIDTH, HEIGHT = 640, 480


def check_video_path(path) -> Path:
    """Returns the absolute path of ``--video FILE`` if a clip may be written there (a new file or a clip this
    command wrote, ending in .mp4 or .gif, with the writer installed); raises ParameterError otherwise."""
    suffix = Path(str(path)).suffix.lower()
    if suffix not in VIDEO_SUFFIXES:
        raise ParameterError(f"--video {str(path)!r} has the suffix {suffix!r}; allowed: {', '.join(VIDEO_SUFFIXES)}")
    if suffix == ".mp4":
        try:
            import imageio_ffmpeg  # noqa: F401
        except ImportError:
            raise ParameterError(f"--video {str(path)!r}: an .mp4 needs imageio-ffmpeg (pip install "
                                 "'mr-stmd-twin[video]'); allowed without it: a .gif") from None
    return check_output_file(path, VIDEO_MARKER, "'twin view --video' clip", "--video")


def _renderer(model: mujoco.MjModel, height: int, width: int) -> mujoco.Renderer:
    try:
        return mujoco.Renderer(model, height=height, width=width)
    except Exception as error:  # no OpenGL backend: GLFW without a display, MUJOCO_GL=disable, ...
        reason = str(error).splitlines()[0] if str(error) else type(error).__name__
        raise ParameterError(f"offscreen rendering is unavailable (MUJOCO_GL = {os.environ.get('MUJOCO_GL', '')!r}: "
                             f"{reason}); allowed: MUJOCO_GL=egl or MUJOCO_GL=osmesa set before the run") from None


def render_frames(model: mujoco.MjModel, motion, magnification: float, *, camera: str = names.MR_STMD_CAMERA,
                  height: int = HEIGHT, width: int = WIDTH) -> np.ndarray:
    """Returns the frames (F, height, width, 3) uint8 of ``motion`` (a :class:`twin.view.Motion`) drawn on
    ``model`` (the compiled scene) from ``camera``, every slide and hinge coordinate magnified."""
    require_finite("magnification", magnification, minimum=0, maximum=1e4)
    if mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_CAMERA, camera) < 0:
        allowed = [model.camera(i).name for i in range(model.ncam)]
        raise ParameterError(f"camera = {camera!r} is unknown; allowed: {', '.join(allowed)}")
    data = mujoco.MjData(model)
    columns = []
    for joint in range(model.njnt):
        name = model.joint(joint).name
        if name in motion.qpos:
            address = int(model.jnt_qposadr[joint])
            rest = model.qpos0[address]
            columns.append((address, rest + magnification * (np.asarray(motion.qpos[name], dtype=float) - rest)))
    frames = np.empty((len(motion.time), height, width, 3), dtype=np.uint8)
    renderer = _renderer(model, height, width)
    try:
        for k in range(len(motion.time)):
            data.qpos[:] = model.qpos0
            for address, values in columns:
                data.qpos[address] = values[k]
            mujoco.mj_kinematics(model, data)
            mujoco.mj_camlight(model, data)
            renderer.update_scene(data, camera=camera)
            frames[k] = renderer.render()
    finally:
        renderer.close()
    return frames


def _write(path: Path, frames: np.ndarray, frame_rate: float) -> None:
    if path.suffix.lower() == ".gif":
        from PIL import Image

        images = [Image.fromarray(frame) for frame in frames]
        images[0].save(path, format="GIF", save_all=True, append_images=images[1:], loop=0,
                       duration=round(1000.0 / frame_rate), comment=VIDEO_MARKER.encode())
        return
    import imageio_ffmpeg

    height, width = frames.shape[1:3]
    writer = imageio_ffmpeg.write_frames(str(path), (width, height), fps=frame_rate, codec="libx264",
                                         pix_fmt_out="yuv420p", quality=7, macro_block_size=16,
                                         output_params=["-movflags", "+faststart", "-metadata",
                                                        f"comment={VIDEO_MARKER}"],
                                         ffmpeg_log_level="error")
    writer.send(None)
    for frame in frames:
        writer.send(np.ascontiguousarray(frame))
    writer.close()


def write_video(path, scenario, magnification: float, *, camera: str = names.MR_STMD_CAMERA,
                frame_rate: float | None = None) -> tuple[int, float]:
    """Simulates ``scenario`` (a :class:`twin.view.ViewScenario` or file scenario), renders it and writes the
    clip atomically (a temporary file in the same folder, then a rename: never half-written).

    Returns:
      (frames, seconds of video).
    """
    from twin.view import DEFAULT_FRAME_RATE, scene_model, simulate_motion

    path = check_video_path(path)
    frame_rate = DEFAULT_FRAME_RATE if frame_rate is None else frame_rate
    model = scene_model(*scenario.model_parameters())
    model.vis.quality.shadowsize = 1024  # drawing only: the default 4096 shadow map costs most of a frame in software GL
    _renderer(model, 16, 16).close()  # fail before simulating when there is no backend
    motion = simulate_motion(scenario, frame_rate)[0]
    frames = render_frames(model, motion, magnification, camera=camera)
    path.parent.mkdir(parents=True, exist_ok=True)
    handle, temporary = tempfile.mkstemp(prefix=f".{path.name}.", suffix=path.suffix, dir=path.parent)
    os.close(handle)
    try:
        _write(Path(temporary), frames, motion.frame_rate)
        os.chmod(temporary, 0o666 & ~_umask())
        os.replace(temporary, path)
    except BaseException:
        Path(temporary).unlink(missing_ok=True)
        raise
    return len(frames), len(frames) / motion.frame_rate


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask
