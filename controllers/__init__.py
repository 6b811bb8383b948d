"""Control laws of the MR-STMD: pure numpy, no simulator.

A controller takes measured signals (:class:`Measurements`) and returns a command: the desired
damper force in newtons for the ideal damper. The same object runs on the MuJoCo twin, on the modal
simplification and could run on hardware, so nothing here imports mujoco.

The laws' modules compile numba kernels when imported: ``import controllers`` loads none of them (the registry,
controllers.registry, lists the laws without them); the names below that live there (NoControl, PassiveViscous,
SemiActiveController, c1, c2, c3) import their module on first use.
"""

from controllers.compiled_cache import configure as _configure_compiled_cache

_configure_compiled_cache()  # before any kernel is defined (controllers.compiled_cache)

from controllers.measurements import Measurements  # noqa: E402

__all__ = ["Measurements", "NoControl", "PassiveViscous", "SemiActiveController", "c1", "c2", "c3"]


def __getattr__(name: str):
    """The controllers of the laws' modules, imported on first use (with their compiled kernels)."""
    if name in ("NoControl", "PassiveViscous"):
        import controllers.passive as module
    elif name in ("SemiActiveController", "c1", "c2", "c3"):
        import controllers.semi_active as module
    else:
        raise AttributeError(f"module 'controllers' has no attribute {name!r}")
    return getattr(module, name)
