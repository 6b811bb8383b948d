"""See the twin move: a meshcat scene built from the compiled MuJoCo model, animated from a run.

``twin view [SCENARIO] [--html FILE] [--video FILE.mp4|.gif] [--magnification M] [--duration S]``
(``--video``: :mod:`twin.outputs.video`)

How the scene is made. Every body, geom and tendon of the compiled model of ``models/scene.xml``
(the span, its MR-STMD, the shaker, ground and abutments; every number set from the parameters by
:func:`twin.plant.model.build_spec`) becomes a meshcat object, so a change of the model shows without
editing this file. Geoms keep their MJCF colour; a capsule is drawn as a cylinder of its full length
(hemispherical ends left out: 8 mm on a 1.1 m cantilever); a geom type meshcat has no shape for is
drawn as its bounding box. A spatial tendon is drawn as straight pieces between its sites.

How it moves. The run is split into chunks of one animation frame (40 physics steps at 25 frames/s)
with :meth:`twin.engine.simulation.TwinPlant.run`; after each chunk the generalized coordinates ``qpos`` of
every joint are kept. The animation replays them through ``mj_kinematics`` on a separate ``MjData``
of the scene model (joints matched by name), so the poses are MuJoCo's own kinematics of the
recorded state: deck slide x1, stroke x_d, rotor angle, armature. The scene's rotor is always on its
hinge; with the plant's default ``TmdParameters.rotor_model = 'massless'`` (the paper's 2-DOF, no rotor
joint) the recorded rotor angle is x_d / L, the rigid cantilever's kinematics.
The plant's loop is not touched.

Displacements are magnified: every slide and hinge coordinate is drawn at
``qpos0 + magnification * (qpos - qpos0)`` (default :data:`DEFAULT_MAGNIFICATION`; the deck moves
about a millimetre). The damper force is shown twice: the cantilever's colour goes from its own
grey to red as |f_act| rises to the damper's rated force (the model's ``rated_force`` numeric,
40 N), and an arrow beside the mass shows the force on the mass, -f_act, at
:data:`ARROW_LENGTH_PER_NEWTON` (not magnified).

meshcat's server is a separate process that outlives its parent unless killed (SIGTERM, SIGKILL and
``os._exit`` leave orphans; ``Visualizer.close()`` raises). :func:`meshcat_server` starts it, and
kills and reaps it on leaving, also on Ctrl-C and SIGTERM.
"""

from __future__ import annotations

import contextlib
import html
import io
import math
import sys
import threading
import time
import warnings
from dataclasses import dataclass, replace
from pathlib import Path

import mujoco
import numpy as np

from twin.outputs.animation import DEFAULT_FRAME_RATE, DEFAULT_MAGNIFICATION
from twin.outputs.files import atomic_write_text, check_output_file
from twin.plant.parameters import ParameterError, require_excitation_frequency, require_finite
from twin.engine.processes import termination_as_interrupt
from twin.engine.jobs import FrfJob
from twin.engine.factory import make_plant, build_plant
from twin.plant.scenarios import list_scenarios, load_scenario, check_steps, make_excitation
from twin.plant.model import SCENE_XML, build_spec
from twin.plant.law_names import C2, LOCKED, PASSIVE
from twin.plant.record import Record
import base64

__all__ = ["DEFAULT_MAGNIFICATION", "DEFAULT_FRAME_RATE", "ARROW_LENGTH_PER_NEWTON", "ViewScenario",
           "DEFAULT_SCENARIO", "Motion", "Shape", "TwinScene", "FramePoses", "scene_model", "compile_scene",
           "build_scene", "frame_poses", "force_colour", "CommandLog", "CommandRecorder", "static_page", "caption", "simulate_motion", "draw", "meshcat_server", "write_html", "serve",
           "resolve_scenario", "FileScenario"]

#: Marks a page written by ``twin view --html``: only such a page is replaced by a later run.
PAGE_GENERATOR = "mr-stmd-twin view"

#: Length of the force arrow per newton of damper force [m/N] (40 N -> 0.4 m).
ARROW_LENGTH_PER_NEWTON = 0.01
#: Colour of the cantilever at and above the rated damper force (RGB, 0-1).
HOT_COLOUR = (0.9, 0.08, 0.05)
_ARROW_COLOUR = 0xD81B60
_CANTILEVER = "mr_stmd/cantilever"
_MOVING_MASS = "mr_stmd/mass"
_ROTOR_JOINT = "mr_stmd/rotor_angle"
_STROKE_JOINT = "mr_stmd/stroke"
_RATED_FORCE = "mr_stmd/rated_force"
_FALLBACK_RATED_FORCE = 40.0  # N, docs/model.md §1 (used only if the model has no rated_force numeric)
_ROOT = "twin"


# ------------------------------------------------------------------------------------------------
# Scenario
# ------------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class ViewScenario:
    """A harmonic run to watch: one configuration of the twin held at one frequency from rest.

    Attributes:
      name: shown in the page title.
      bridge: bridge preset (nominal, lighter, heavier).
      controller: none, passive, C1, C2 or C3 (as ``twin frf --controller``).
      damping_gain: beta [-].
      residual_force: F0 of the damper [N].
      damper: damper model name.
      force_amplitude: Fw [N].
      frequency_source: how C1-C3 know the frequency: zero_crossings (the paper's estimator) or known.
      frequency_hz: excitation frequency [Hz].
      duration: simulated time [s].
    """

    name: str = "default"
    bridge: str = "nominal"
    controller: str = C2
    damping_gain: float = 0.7
    residual_force: float = 2.0
    damper: str = "ideal"
    force_amplitude: float = 230.0
    frequency_source: str = "zero_crossings"
    frequency_hz: float = 3.0
    duration: float = 10.0

    def __post_init__(self):
        require_excitation_frequency("frequency_hz", self.frequency_hz)  # at the 1 ms control tick
        require_finite("duration", self.duration, "s", minimum=0, maximum=600)

    @property
    def job(self):
        """Returns the plant's configuration as a :class:`twin.engine.jobs.FrfJob` (validates every field)."""
        return FrfJob(bridge=self.bridge, controller=self.controller, damping_gain=self.damping_gain,
                      residual_force=self.residual_force, damper=self.damper, force_amplitude=self.force_amplitude,
                      frequency_source=self.frequency_source, plant="twin", refined_peaks=0)

    def model_parameters(self) -> tuple:
        """Returns (bridge, tmd, shaker, settings) of the plant, for the scene."""
        job = self.job
        return job.bridge_parameters, job.tmd, job.shaker, job.settings

    def make_plant(self):
        """Returns the TwinPlant at rest."""
        return make_plant(self.job)

    def start(self, plant) -> None:
        """The harmonic run starts from rest: nothing to do."""

    def advance(self, plant, duration: float):
        """Runs the plant on for ``duration`` [s] under the harmonic force; returns the Record."""
        return plant.run(self.frequency_hz, self.force_amplitude, duration)

    @property
    def description(self) -> str:
        """Returns one line saying what runs."""
        law = {LOCKED: "MR-STMD locked", PASSIVE: f"passive TMD {self.damping_gain:g} c2"}.get(
            self.controller, f"{self.controller} at damping gain {self.damping_gain:g}")
        return (f"{self.name}: {self.bridge} bridge, {law}, {self.damper} damper, F0 = {self.residual_force:g} N, "
                f"Fw = {self.force_amplitude:g} N at {self.frequency_hz:g} Hz from rest, {self.duration:g} s")


#: The built-in scenario: nominal bridge, C2 at damping gain 0.7, F0 = 2 N, ideal damper (8), Fw = 230 N
#: at 3.0 Hz (between the two peaks of the passive TMD), from rest, 10 s.
DEFAULT_SCENARIO = ViewScenario()


def resolve_scenario(name: str | None):
    """Returns the scenario to view: the built-in default, or a :class:`FileScenario` of ``twin.plant.scenarios``
    (a built-in scenario name, see ``twin scenarios``, or a TOML file).

    Raises:
      ParameterError: unknown name or bad file (one line naming it and what is allowed).
    """
    if name in (None, "default"):
        return DEFAULT_SCENARIO
    if not Path(name).is_file() and name not in {n for n, _ in list_scenarios()}:
        raise ParameterError(f"scenario = {name!r} is neither a built-in nor a file; allowed: default, "
                             f"{', '.join(n for n, _ in list_scenarios())}, or the path of a .toml file")
    return FileScenario(load_scenario(name))


@dataclass(frozen=True)
class FileScenario:
    """A scenario of ``twin.plant.scenarios`` (a built-in name or a TOML file) to watch: any excitation, controller,
    damper and bridge drift the file describes, run on the MuJoCo twin from its start.

    Attributes:
      scenario: the validated :class:`twin.plant.scenarios.Scenario`.
      duration: simulated time to show [s] (default: the scenario's own duration).
    """

    scenario: object
    duration: float | None = None

    def __post_init__(self):
        if self.duration is None:
            object.__setattr__(self, "duration", self.scenario.duration)
        require_finite("duration", self.duration, "s", minimum=0, maximum=600)
        check_steps(self.duration, self.scenario.settings.timestep, "duration")

    @property
    def name(self) -> str:
        return self.scenario.name

    @property
    def description(self) -> str:
        return f"{self.scenario.name}: {self.scenario.description}, {self.duration:g} s"

    def model_parameters(self) -> tuple:
        """Returns (bridge, tmd, shaker, settings) of the plant, for the scene."""
        s = self.scenario
        return s.bridge, s.tmd, s.shaker, s.settings

    def make_plant(self):
        """Returns the scenario's TwinPlant at rest, with its excitation."""
        plant = build_plant(self.scenario)
        plant.view_excitation = make_excitation(self.scenario)
        return plant

    def start(self, plant) -> None:
        """Puts the excitation's initial state in place (a free decay's displaced deck) without a step."""
        plant.run_excitation(plant.view_excitation, 0.0)

    def advance(self, plant, duration: float):
        """Runs the plant on for ``duration`` [s] under the scenario's excitation; returns the Record."""
        return plant.run_excitation(plant.view_excitation, duration)


# ------------------------------------------------------------------------------------------------
# The scene: one shape per geom and per tendon piece
# ------------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class Shape:
    """One meshcat object.

    Attributes:
      path: meshcat path below the root.
      kind: 'box', 'sphere', 'ellipsoid' or 'cylinder' (meshcat's cylinder axis is its local y).
      size: box edge lengths [m] / sphere radius / ellipsoid radii / (cylinder height, radius).
      rgba: colour (0-1).
      body: MuJoCo body id it moves with (0: static), or -1 for a tendon piece.
      local: 4x4 pose in the body frame (geoms), identity for tendon pieces.
      source: the MuJoCo element it draws ('geom NAME' or 'tendon NAME piece K').
    """

    path: str
    kind: str
    size: tuple
    rgba: tuple
    body: int
    local: np.ndarray
    source: str


@dataclass
class TwinScene:
    """The scene model and what is drawn of it.

    Attributes:
      model: the compiled scene model (a separate model from the plant's; joints matched by name).
      shapes: every drawn object.
      tendon_pieces: (tendon id, site id a, site id b, shape index) for each straight tendon piece.
      cantilever_shape: index of the cantilever's shape, or None if the model has none.
      rated_force: force at which the cantilever is fully red [N].
      moving_mass_body: body id of the MR-STMD mass (the arrow's anchor), or None.
    """

    model: mujoco.MjModel
    shapes: list[Shape]
    tendon_pieces: list[tuple[int, int, int, int]]
    cantilever_shape: int | None
    rated_force: float
    moving_mass_body: int | None

    def body_path(self, body: int) -> str:
        """Returns the meshcat path of a body's node."""
        return f"{_ROOT}/bodies/{_safe(self.model.body(body).name or f'body_{body}')}"


def _safe(name: str) -> str:
    return name.replace("/", ".")


def _pose(pos, quat) -> np.ndarray:
    matrix = np.eye(4)
    rotation = np.empty(9)
    mujoco.mju_quat2Mat(rotation, np.asarray(quat, dtype=float))
    matrix[:3, :3] = rotation.reshape(3, 3)
    matrix[:3, 3] = pos
    return matrix


# meshcat's cylinder runs along its local y; MuJoCo's along z: turn +90 degrees about x (y -> z).
_Y_TO_Z = np.array([[1.0, 0, 0, 0], [0, 0, -1, 0], [0, 1, 0, 0], [0, 0, 0, 1]])


def _geom_colour(model: mujoco.MjModel, geom: int) -> tuple:
    rgba = np.array(model.geom_rgba[geom], dtype=float)
    material = model.geom_matid[geom]
    if material >= 0:
        rgba = np.array(model.mat_rgba[material], dtype=float)
        texture = model.mat_texid[material, int(mujoco.mjtTextureRole.mjTEXROLE_RGB)]
        if texture >= 0:  # a textured geom is drawn in its texture's mean colour
            start = model.tex_adr[texture]
            count = model.tex_width[texture] * model.tex_height[texture] * model.tex_nchannel[texture]
            channels = model.tex_nchannel[texture]
            pixels = np.asarray(model.tex_data[start:start + count], dtype=float).reshape(-1, channels)
            rgba[:3] *= pixels[:, :3].mean(axis=0) / 255.0
    return tuple(float(c) for c in rgba)


def _geom_shape(model: mujoco.MjModel, geom: int) -> tuple[str, tuple, np.ndarray]:
    """Returns (kind, size, correction of the local pose) of one geom."""
    kind, size = int(model.geom_type[geom]), model.geom_size[geom]
    g = mujoco.mjtGeom
    if kind == int(g.mjGEOM_BOX):
        return "box", tuple(2 * size), np.eye(4)
    if kind == int(g.mjGEOM_SPHERE):
        return "sphere", (float(size[0]),), np.eye(4)
    if kind == int(g.mjGEOM_ELLIPSOID):
        return "ellipsoid", tuple(size), np.eye(4)
    if kind == int(g.mjGEOM_CYLINDER):
        return "cylinder", (2 * float(size[1]), float(size[0])), _Y_TO_Z
    if kind == int(g.mjGEOM_CAPSULE):
        return "cylinder", (2 * float(size[1] + size[0]), float(size[0])), _Y_TO_Z
    if kind == int(g.mjGEOM_PLANE):  # a slab 10 mm thick below the plane; an infinite plane is drawn 40 m wide
        half = [s if s > 0 else 20.0 for s in size[:2]]
        return "box", (2 * half[0], 2 * half[1], 0.01), _translation([0, 0, -0.005])
    centre, half = model.geom_aabb[geom][:3], model.geom_aabb[geom][3:]
    return "box", tuple(2 * half), _translation(centre)


def _translation(offset) -> np.ndarray:
    matrix = np.eye(4)
    matrix[:3, 3] = offset
    return matrix


def build_scene(model: mujoco.MjModel) -> TwinScene:
    """Returns the scene of a compiled model: a shape per visible geom (groups 0-2, as MuJoCo's
    viewer shows by default) and per straight piece of each spatial tendon between two sites."""
    shapes = []
    cantilever = None
    for geom in range(model.ngeom):
        if model.geom_group[geom] > 2 or model.geom_rgba[geom][3] == 0:
            continue
        name = model.geom(geom).name or f"geom_{geom}"
        body = int(model.geom_bodyid[geom])
        kind, size, correction = _geom_shape(model, geom)
        local = _pose(model.geom_pos[geom], model.geom_quat[geom]) @ correction
        body_name = _safe(model.body(body).name or f"body_{body}")
        if name == _CANTILEVER:
            cantilever = len(shapes)
        shapes.append(Shape(f"{_ROOT}/bodies/{body_name}/{_safe(name)}", kind, tuple(float(s) for s in size),
                            _geom_colour(model, geom), body, local, f"geom {name}"))
    pieces = []
    for tendon in range(model.ntendon):
        start, count = model.tendon_adr[tendon], model.tendon_num[tendon]
        sites = [int(model.wrap_objid[w]) for w in range(start, start + count)
                 if int(model.wrap_type[w]) == int(mujoco.mjtWrap.mjWRAP_SITE)]
        name = model.tendon(tendon).name or f"tendon_{tendon}"
        for k, (a, b) in enumerate(zip(sites[:-1], sites[1:])):
            pieces.append((tendon, a, b, len(shapes)))
            shapes.append(Shape(f"{_ROOT}/tendons/{_safe(name)}/piece_{k}", "cylinder",
                                (1.0, float(model.tendon_width[tendon])),
                                tuple(float(c) for c in model.tendon_rgba[tendon]),
                                -1, np.eye(4), f"tendon {name} piece {k}"))
    try:
        rated = float(model.numeric(_RATED_FORCE).data[0])
    except KeyError:
        rated = _FALLBACK_RATED_FORCE
    try:
        mass_body = model.body(_MOVING_MASS).id
    except KeyError:
        mass_body = None
    return TwinScene(model, shapes, pieces, cantilever, rated, mass_body)


def scene_model(bridge, tmd, shaker, settings) -> mujoco.MjModel:
    """Returns the compiled ``models/scene.xml`` with the given parameters (as the plant's model), its rotor
    on its hinge (the prototype rotor's kinematics) whatever the plant's ``rotor_model``, so that the
    cantilever can be drawn turning."""
    with _quiet_empty_prefix():
        return compile_scene(build_spec(bridge, replace(tmd, rotor_model="prototype"), shaker, settings,
                                        path=SCENE_XML))


def compile_scene(spec: mujoco.MjSpec) -> mujoco.MjModel:
    """Compiles a scene spec without MuJoCo's warning about its empty attach prefix."""
    with _quiet_empty_prefix():
        return spec.compile()


@contextlib.contextmanager
def _quiet_empty_prefix():
    """scene.xml attaches the span with an empty prefix (so that the names equal the plant's); MuJoCo
    warns, on stderr and as a UserWarning, that such a spec may not save correctly, which does not
    matter for drawing it. Other MuJoCo warnings still reach the previous handler."""
    previous = mujoco.get_mju_user_warning()

    def handler(message):
        if "empty prefix" in message:
            return
        if previous is not None:
            previous(message)
        else:
            sys.stderr.write(f"WARNING: {message}\n")

    mujoco.set_mju_user_warning(handler)
    try:
        with warnings.catch_warnings():
            warnings.filterwarnings("ignore", message="Attaching a spec with an empty prefix")
            yield
    finally:
        mujoco.set_mju_user_warning(previous)


# ------------------------------------------------------------------------------------------------
# Motion: recorded coordinates -> poses per frame
# ------------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class Motion:
    """What the animation shows.

    Attributes:
      time: frame times [s], evenly spaced.
      qpos: joint name -> its coordinate at each frame (slide [m], hinge [rad]).
      damper_force: f_act at each frame [N] (+f on the deck, -f on the mass).
    """

    time: np.ndarray
    qpos: dict[str, np.ndarray]
    damper_force: np.ndarray

    @property
    def frame_rate(self) -> float:
        """Returns the frames per second [1/s]."""
        return 1.0 / float(self.time[1] - self.time[0]) if len(self.time) > 1 else DEFAULT_FRAME_RATE


@dataclass(frozen=True)
class FramePoses:
    """World poses per frame: body_pos (F, nbody, 3) [m], body_quat (F, nbody, 4) (w, x, y, z),
    site_pos (F, nsite, 3) [m] (tendon ends)."""

    body_pos: np.ndarray
    body_quat: np.ndarray
    site_pos: np.ndarray


_SCALAR_JOINTS = (int(mujoco.mjtJoint.mjJNT_SLIDE), int(mujoco.mjtJoint.mjJNT_HINGE))


def frame_poses(model: mujoco.MjModel, motion: Motion, magnification: float) -> FramePoses:
    """Returns the poses of every body and site at every frame, coordinates magnified.

    Each slide and hinge coordinate is set to ``qpos0 + magnification * (q - qpos0)`` on a separate
    ``MjData`` of ``model`` and ``mj_kinematics`` computes the poses; joints of ``model`` that the
    motion does not name stay at qpos0.
    """
    require_finite("magnification", magnification, minimum=0, maximum=1e4)
    data = mujoco.MjData(model)
    frames = len(motion.time)
    columns = []
    for joint in range(model.njnt):
        name = model.joint(joint).name
        if name in motion.qpos and int(model.jnt_type[joint]) in _SCALAR_JOINTS:
            address = int(model.jnt_qposadr[joint])
            rest = model.qpos0[address]
            columns.append((address, rest + magnification * (np.asarray(motion.qpos[name], dtype=float) - rest)))
    body_pos = np.empty((frames, model.nbody, 3))
    body_quat = np.empty((frames, model.nbody, 4))
    site_pos = np.empty((frames, model.nsite, 3))
    for k in range(frames):
        data.qpos[:] = model.qpos0
        for address, values in columns:
            data.qpos[address] = values[k]
        mujoco.mj_kinematics(model, data)
        body_pos[k], body_quat[k], site_pos[k] = data.xpos, data.xquat, data.site_xpos
    return FramePoses(body_pos, body_quat, site_pos)


def force_colour(force, rated_force: float, base_rgb) -> np.ndarray:
    """Returns the cantilever colour(s): from ``base_rgb`` at zero force, linearly to
    :data:`HOT_COLOUR` at |force| >= rated_force (RGB, 0-1; shape (..., 3))."""
    share = np.clip(np.abs(np.asarray(force, dtype=float)) / rated_force, 0.0, 1.0)[..., None]
    return (1 - share) * np.asarray(base_rgb[:3], dtype=float) + share * np.asarray(HOT_COLOUR)


def _segment_pose(a: np.ndarray, b: np.ndarray) -> tuple[np.ndarray, float]:
    """Returns the rotation+translation putting meshcat's unit y-cylinder between a and b, and |b - a|."""
    axis = b - a
    length = float(np.linalg.norm(axis))
    matrix = np.eye(4)
    matrix[:3, 3] = 0.5 * (a + b)
    if length > 0:
        y = axis / length
        helper = np.array([1.0, 0, 0]) if abs(y[0]) < 0.9 else np.array([0, 0, 1.0])
        x = np.cross(y, helper)
        x /= np.linalg.norm(x)
        matrix[:3, :3] = np.column_stack([x, y, np.cross(x, y)])
    return matrix, length


# ------------------------------------------------------------------------------------------------
# Running a scenario
# ------------------------------------------------------------------------------------------------


class CommandLog:
    """Wraps a controller and keeps every command it returns (the desired force f_des with the ideal
    damper), for the force-tracking figure; passes ``reset`` and attribute reads through."""

    def __init__(self, controller):
        self.controller = controller
        self.time, self.command = [], []

    def reset(self) -> None:
        self.controller.reset()
        self.time.clear()
        self.command.clear()

    def __call__(self, measurements) -> float:
        command = self.controller(measurements)
        self.time.append(measurements.time)
        self.command.append(command)
        return command

    def __getattr__(self, name):
        return getattr(self.controller, name)


def _concatenate(records):
    energy = None if records[0].energy is None else np.concatenate([r.energy for r in records])
    names = ("time", "deck_displacement", "stroke", "stroke_velocity", "damper_force", "disturbing_force",
             "deck_velocity", "stop_force")
    return Record(**{n: np.concatenate([getattr(r, n) for r in records]) for n in names}, energy=energy)


def simulate_motion(scenario: ViewScenario, frame_rate: float = DEFAULT_FRAME_RATE):
    """Runs the scenario on the MuJoCo twin in chunks of one frame.

    Returns:
      (motion, record, commands): the :class:`Motion` (qpos of every plant joint and f_act at each frame,
      the first frame at rest), the whole :class:`twin.plant.record.Record` at the physics rate, and the
      :class:`CommandLog` of the controller's commands at the control rate.
    """
    require_finite("frame_rate", frame_rate, "1/s", minimum=0, maximum=1000)
    plant = scenario.make_plant()
    plant.controller = commands = CommandLog(plant.controller)
    plant.reset()
    scenario.start(plant)
    step = plant.model.opt.timestep
    steps = max(1, int(round(1.0 / (frame_rate * step))))
    frames = max(1, int(round(scenario.duration / (steps * step))))
    joints = [plant.model.joint(j) for j in range(plant.model.njnt)]
    qpos = {j.name: np.empty(frames + 1) for j in joints}
    force = np.empty(frames + 1)
    records = []

    def keep(k):
        for j in joints:
            qpos[j.name][k] = plant.data.qpos[j.qposadr[0]]
        force[k] = plant.last_damper_force

    keep(0)
    for k in range(1, frames + 1):
        records.append(scenario.advance(plant, steps * step))
        keep(k)
    if _ROTOR_JOINT not in qpos:  # rotor_model 'massless': the rotor turns with the mass, angle x_d / L
        qpos[_ROTOR_JOINT] = qpos[_STROKE_JOINT] / plant.tmd.lever_arm
    motion = Motion(time=np.arange(frames + 1) * steps * step, qpos=qpos, damper_force=force)
    return motion, _concatenate(records), commands


# ------------------------------------------------------------------------------------------------
# meshcat
# ------------------------------------------------------------------------------------------------


def _meshcat_geometry(shape: Shape):
    import meshcat.geometry as g

    if shape.kind == "box":
        return g.Box(list(shape.size))
    if shape.kind == "sphere":
        return g.Sphere(shape.size[0])
    if shape.kind == "ellipsoid":
        return g.Ellipsoid(list(shape.size))
    return g.Cylinder(shape.size[0], shape.size[1])


def _hex(rgb) -> int:
    r, g, b = (int(round(255 * min(max(c, 0.0), 1.0))) for c in rgb[:3])
    return (r << 16) + (g << 8) + b


def draw(vis, scene: TwinScene, motion: Motion, magnification: float = DEFAULT_MAGNIFICATION,
         arrow_length_per_newton: float | None = None) -> None:
    """Sends the scene and its looping animation to a meshcat visualizer. The arrow's length per newton
    defaults to :data:`ARROW_LENGTH_PER_NEWTON` scaled so that the scene's rated force draws as long as the
    prototype's 40 N (0.4 m)."""
    if arrow_length_per_newton is None:
        arrow_length_per_newton = ARROW_LENGTH_PER_NEWTON * _FALLBACK_RATED_FORCE / scene.rated_force
    import meshcat.geometry as g
    from meshcat.animation import Animation

    model = scene.model
    poses = frame_poses(model, motion, magnification)
    for shape in scene.shapes:
        opacity = shape.rgba[3]
        material = g.MeshLambertMaterial(color=_hex(shape.rgba), opacity=opacity, transparent=opacity < 1)
        vis[shape.path].set_object(_meshcat_geometry(shape), material)
        vis[shape.path].set_transform(shape.local)
    arrow = f"{_ROOT}/damper_force_on_mass"
    if scene.moving_mass_body is not None:
        material = g.MeshLambertMaterial(color=_ARROW_COLOUR)
        vis[f"{arrow}/shaft"].set_object(g.Cylinder(0.85, 0.012), material)
        vis[f"{arrow}/shaft"].set_transform(_translation([0, 0.425, 0]))
        vis[f"{arrow}/head"].set_object(g.Cylinder(0.15, radiusTop=0.0, radiusBottom=0.035), material)
        vis[f"{arrow}/head"].set_transform(_translation([0, 0.925, 0]))
    vis["/Grid"].set_property("visible", False)  # the scene has its own ground
    vis["/Axes"].set_property("visible", False)
    _set_camera(vis, _camera_target(scene, poses))

    animation = Animation(default_framerate=motion.frame_rate)
    moving = [b for b in range(1, model.nbody) if any(s.body == b for s in scene.shapes)]
    base = scene.shapes[scene.cantilever_shape].rgba if scene.cantilever_shape is not None else None
    colours = force_colour(motion.damper_force, scene.rated_force, base) if base is not None else None
    mass_half_width = 0.0
    if scene.moving_mass_body is not None:
        boxes = [s.size for s in scene.shapes if s.body == scene.moving_mass_body and s.kind == "box"]
        mass_half_width = max((b[1] / 2 for b in boxes), default=0.05)
    for k in range(len(motion.time)):
        with animation.at_frame(vis, k) as frame:
            for body in moving:
                frame[scene.body_path(body)].set_transform(_pose(poses.body_pos[k, body], poses.body_quat[k, body]))
            for _, a, b, index in scene.tendon_pieces:
                matrix, length = _segment_pose(poses.site_pos[k, a], poses.site_pos[k, b])
                node = frame[scene.shapes[index].path]
                node.set_transform(matrix)
                node.set_property("scale", "vector3", [1.0, max(length, 1e-6), 1.0])
            if colours is not None:
                # meshcat keeps a path's mesh in its child "<object>"; the colour track binds to that mesh.
                frame[scene.shapes[scene.cantilever_shape].path + "/<object>"].set_property("material.color", "color",
                                                                             [float(c) for c in colours[k]])
            if scene.moving_mass_body is not None:
                # The force on the mass is -f_act, vertical; a signed scale flips the arrow through zero.
                length = -motion.damper_force[k] * arrow_length_per_newton
                length = length if abs(length) > 1e-4 else math.copysign(1e-4, length)
                anchor = poses.body_pos[k, scene.moving_mass_body] + [0.0, -(mass_half_width + 0.04), 0.0]
                node = frame[arrow]
                node.set_transform(_translation(anchor) @ _Y_TO_Z)
                node.set_property("scale", "vector3", [1.0, float(length), 1.0])
    vis.window.send(_animation_command(animation, play=True, repetitions=math.inf))


def _animation_command(animation, **options):
    """Returns meshcat's SetAnimation command stored at a path the server walks after the scene, so
    that a browser connecting later gets the objects first and the colour track binds to the
    cantilever's mesh (at the root, where meshcat puts it, it would come first)."""
    from meshcat.commands import SetAnimation

    lowered = SetAnimation(animation, **options).lower()
    return _Lowered(lowered | {"path": f"/meshcat/{_ROOT}_animation"})


class _Lowered:
    """A meshcat command given by its lowered dict."""

    def __init__(self, lowered: dict):
        self.lowered = lowered

    def lower(self) -> dict:
        return self.lowered


def _camera_target(scene: TwinScene, poses: FramePoses) -> np.ndarray:
    """Returns the point the camera looks at: the middle of the MR-STMD (its rotor and mass) at rest."""
    bodies = [scene.moving_mass_body] if scene.moving_mass_body is not None else []
    if scene.cantilever_shape is not None:
        bodies.append(scene.shapes[scene.cantilever_shape].body)
    return poses.body_pos[0, bodies].mean(axis=0) if bodies else np.zeros(3)


def _set_camera(vis, target) -> None:
    """Aims meshcat's camera at ``target`` [m] from the front (-y), a little to the right and above.

    meshcat's orbit camera always looks at the origin, so the whole model is shifted by -target (the
    shift is the only transform of the root node). The camera's position is given in three.js's y-up
    frame: (x, z, -y) of the world."""
    vis[_ROOT].set_transform(_translation(-np.asarray(target)))
    vis["/Cameras/default/rotated/<object>"].set_property("position", [0.75, 0.55, 1.9])


def _drain(stream) -> None:
    for _ in iter(lambda: stream.read(4096), b""):
        pass


@contextlib.contextmanager
def meshcat_server():
    """Starts a meshcat server process; yields (visualizer, process, web URL); kills and reaps the
    process on leaving, whatever the reason (meshcat's own atexit hook does not run on SIGTERM)."""
    import meshcat
    from meshcat.servers.zmqserver import start_zmq_server_as_subprocess

    process, zmq_url, web_url = start_zmq_server_as_subprocess()
    vis = None
    try:
        # The server logs to pipes; read them so that a long session cannot fill them and block it.
        for stream in (process.stdout, process.stderr):
            threading.Thread(target=_drain, args=(stream,), daemon=True).start()
        with contextlib.redirect_stdout(io.StringIO()):  # meshcat prints its URL; we print our own line
            vis = meshcat.Visualizer(zmq_url=zmq_url)
        yield vis, process, web_url
    finally:
        if vis is not None:
            vis.window.zmq_socket.close(linger=0)
        process.kill()
        process.wait()


class CommandRecorder:
    """A meshcat window that keeps the commands instead of sending them (for a static page)."""

    def __init__(self):
        self.commands: list[bytes] = []

    def send(self, command) -> None:
        import umsgpack

        self.commands.append(umsgpack.packb(command.lower()))


def static_page(commands: list[bytes], title: str, caption_text: str) -> str:
    """Returns a self-contained page: meshcat's viewer script inlined and the commands run in order.

    meshcat's own ``static_html()`` asks the server for its scene tree, which puts the animation
    (stored at the root) before the objects and loads each command through an asynchronous fetch;
    a track on a mesh's material then binds to a placeholder and fails. Here every command is
    decoded and handled synchronously, in the order it was sent.
    """
    import meshcat

    script = (Path(meshcat.__file__).parent / "viewer" / "dist" / "main.min.js").read_text(encoding="utf-8")
    blobs = ",\n".join(f'"{base64.b64encode(c).decode("ascii")}"' for c in commands)
    return f"""<!DOCTYPE html>
<html>
<head><meta charset="utf-8"><meta name="generator" content="{PAGE_GENERATOR}"><title>{html.escape(title)}</title>
<style>body {{margin: 0;}} #meshcat-pane {{width: 100vw; height: 100vh; overflow: hidden;}}
#caption {{position: fixed; left: 8px; bottom: 8px; z-index: 10; font: 12px sans-serif; color: #222;
background: rgba(255, 255, 255, 0.8); padding: 4px 6px; max-width: 70vw;}}</style></head>
<body>
<div id="meshcat-pane"></div>
<div id="caption">{html.escape(caption_text)}</div>
<script>{script}</script>
<script>
var viewer = new MeshCat.Viewer(document.getElementById("meshcat-pane"));
[{blobs}].forEach(function (blob) {{
  viewer.handle_command_bytearray(Uint8Array.from(atob(blob), function (c) {{ return c.charCodeAt(0); }}));
}});
</script>
</body>
</html>
"""


def caption(scenario: ViewScenario, magnification: float, rated_force: float = _FALLBACK_RATED_FORCE) -> str:
    """Returns the line printed under the animation (what is shown and at what scale)."""
    return (f"{scenario.description}. Displacements and rotations x{magnification:g}. Cantilever grey -> red "
            f"with |f_act| up to the rated {rated_force:g} N; arrow: force on the mass, "
            f"{1000 * ARROW_LENGTH_PER_NEWTON:g} mm/N.")


def check_html_path(path) -> Path:
    """Returns the absolute path of ``--html FILE`` if the page may be written there: a new file or a page
    this command wrote before (never a user's file, a folder or a link); raises ParameterError otherwise."""
    return check_output_file(path, PAGE_GENERATOR, "'twin view --html' page", "--html")


def _prepare(scenario: ViewScenario, frame_rate: float):
    motion, record, commands = simulate_motion(scenario, frame_rate)
    parameters = scenario.model_parameters()
    # colour scale and arrow follow the device's rated force (a designed or full-scale MR-STMD), not the 40 N of
    # the prototype's model file
    scene = replace(build_scene(scene_model(*parameters)), rated_force=parameters[1].rated_force)
    return scene, motion, record, commands


def write_html(path: Path, scenario: ViewScenario = DEFAULT_SCENARIO, magnification: float = DEFAULT_MAGNIFICATION,
               frame_rate: float = DEFAULT_FRAME_RATE, prepared=None):
    """Writes the self-contained looping animation (three.js inlined; plays offline) atomically.

    Args:
      prepared: (scene, motion, record, commands) of an earlier run, to draw without simulating again.

    Returns:
      (scene, motion, record, commands).
    """
    require_finite("magnification", magnification, minimum=0, maximum=1e4)
    path = check_html_path(path)
    import meshcat

    prepared = prepared or _prepare(scenario, frame_rate)
    scene, motion = prepared[:2]
    recorder = CommandRecorder()
    draw(meshcat.Visualizer(window=recorder), scene, motion, magnification)
    path.parent.mkdir(parents=True, exist_ok=True)
    atomic_write_text(path, static_page(recorder.commands, f"MR-STMD twin: {scenario.name}",
                                    caption(scenario, magnification, scene.rated_force)))
    return prepared


def serve(scenario: ViewScenario = DEFAULT_SCENARIO, magnification: float = DEFAULT_MAGNIFICATION,
          frame_rate: float = DEFAULT_FRAME_RATE, out=print) -> None:
    """Shows the animation live in meshcat's web viewer until Ctrl-C, SIGTERM or SIGHUP (its terminal
    closed), then stops the server."""
    require_finite("magnification", magnification, minimum=0, maximum=1e4)
    scene, motion = _prepare(scenario, frame_rate)[:2]
    with termination_as_interrupt(), meshcat_server() as (vis, process, url):
        draw(vis, scene, motion, magnification)
        text = caption(scenario, magnification, scene.rated_force)
        out(f"twin view: open {url}  (meshcat server pid {process.pid}; {text}) Ctrl-C stops it.", flush=True)
        while process.poll() is None:
            time.sleep(0.2)
        raise RuntimeError(f"the meshcat server stopped by itself (exit code {process.returncode})")
