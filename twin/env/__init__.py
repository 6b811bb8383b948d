"""Reinforcement-learning environments of the MR-STMD twin.

Two entry points, one physics (the MuJoCo twin, :class:`twin.engine.simulation.TwinPlant`):

* ``twin.env.load(task_name, seed=..., **task_kwargs)``: a ``dm_control.rl.control.Environment`` in the
  suite's shapes: a :class:`twin.env.physics.TwinPhysics` (a ``dm_control.mujoco.Physics`` with named
  accessors ``deck_displacement()``, ``stroke()``, ... and ``render()``) and a ``base.Task`` per task name
  in :data:`TASKS`. The tasks, their action and observation specs with units and the reward are in
  :mod:`twin.env.tasks`; reference policies (passive TMD, the paper's C2, the switching laws, random) in
  :mod:`twin.env.policies`.
* ``twin.env.make(...)``: the hand-written ``dm_env.Environment`` (:mod:`twin.env.direct`), which behaves as
  the ``harmonic`` task and also runs the modal plant and the scenarios.

Importing this package is cheap: dm_control (about 1-2 s to import) is imported only by :func:`load`,
:mod:`twin.env.physics`, :mod:`twin.env.tasks` and :mod:`twin.env.policies`, never by the command line.
"""

from __future__ import annotations

import functools
import importlib

from twin.env.direct import (OBSERVATION_UNITS, PLANTS, TASKS, HeldCommand, MrStmdEnv, flattened_observation_keys,
                             make)

__all__ = ["TASKS", "load", "loader", "make", "HeldCommand", "MrStmdEnv", "OBSERVATION_UNITS", "PLANTS", "policies", "tasks",
           "physics", "flattened_observation_keys"]



def load(task_name: str, *, seed=None, **task_kwargs):
    """Returns the ``dm_control.rl.control.Environment`` of the task ``task_name`` (one of :data:`TASKS`).

    Args:
      task_name: 'harmonic', 'detuned', 'drifting', 'real_damper' or 'wolgograd' (:mod:`twin.env.tasks`).
      seed: the task's ``random`` (``base.Task(random=seed)``, as a dm_control suite task: None, an integer
        0 to 2**32 - 1 or a ``numpy.random.RandomState``), from which every draw comes: the same seed gives
        the identical sequence of episodes, and gymnasium's ``reset(seed=s)`` through shimmy (which replaces
        the task's ``random`` by ``RandomState(s)``) gives the episode of ``load(task_name, seed=s)``.
      **task_kwargs: the task's options (:func:`twin.env.tasks.build`), e.g. ``control_decimation=10``.

    Raises:
      ParameterError: an unknown task name (the message lists the names) or option, a value out of range, or a
        bridge the device was not made for (the prototype on ``bridge='wolgograd'``: a mass ratio outside
        ``MASS_RATIO_RANGE``, as the command line refuses it).
    """
    from twin.env.tasks import build

    return build(task_name, seed=seed, **task_kwargs)


def loader(task_name: str, *, seed=None, **task_kwargs):
    """Returns a zero-argument callable that builds ``load(task_name, seed=seed, **task_kwargs)``: the
    ``environment_loader`` of ``dm_control.viewer.launch``. The name and options are checked now.

    On a machine with a display::

        python -c "from dm_control import viewer; from twin import env; viewer.launch(env.loader('harmonic'), policy=env.policies.c2('harmonic'))"
    """
    from twin.env.tasks import check_options

    check_options(task_name, task_kwargs)
    return functools.partial(load, task_name, seed=seed, **task_kwargs)


def __getattr__(name):
    if name in ("policies", "tasks", "physics"):
        return importlib.import_module(f"twin.env.{name}")
    raise AttributeError(f"module 'twin.env' has no attribute {name!r}")
