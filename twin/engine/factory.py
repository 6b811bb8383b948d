"""The one place where plants and controllers are built: from an FRF job (:class:`twin.engine.jobs.FrfJob`) or
from a scenario (:class:`twin.plant.scenarios.Scenario`).

* the controller: the locked reference (NoControl), a passive viscous law, or C1-C3 designed for a bridge;
* the plant: the MuJoCo twin (:class:`twin.engine.simulation.TwinPlant`) or the modal model
  (:class:`twin.engine.modal_plant.ModalPlant`) with the ideal damper (7)-(8), or the experiments' chain
  (:func:`twin.engine.measured.make_mr_plant`: force tracking, sensors, the MR damper).
"""

from __future__ import annotations

from controllers import c1, c2, c3
from controllers.force_tracking import ForceTrackingController
from twin.engine.measured import TRACKING_RESIDUAL_FORCE, bingham_model, make_mr_plant
from twin.engine.modal_plant import ModalPlant
from twin.engine.simulation import TwinPlant
from twin.plant import scenarios
from twin.plant.dampers import DAMPER_MODELS
from twin.plant.laws import design_controller
from twin.plant.parameters import ParameterError

__all__ = ["make_controller", "make_plant", "build_plant"]

_SEMI_ACTIVE = {"C1": c1, "C2": c2, "C3": c3}


def make_controller(job):
    """Returns the job's controller (:func:`twin.plant.laws.design_controller`), designed for the job's design
    bridge (by default the bridge simulated), assuming the job's F0."""
    return design_controller(job.controller, damping_gain=job.damping_gain, design_bridge=job.design_bridge_parameters,
                             tmd=job.tmd, residual_force=job.residual_force,
                             control_period=job.settings.control_period, frequency_source=job.frequency_source,
                             classical=job.classical, c_high=job.c_high, c_low=job.c_low)


def make_plant(job):
    """Returns the plant (MuJoCo twin or modal model) with the job's controller and damper."""
    locked = job.controller == "none"
    controller = make_controller(job)
    if job.damper == "mr":  # the experiments' chain: force tracking, sensors, MR damper (twin.engine.measured)
        if job.plant != "twin":
            raise ParameterError(f"plant = {job.plant!r} is out of range with damper = 'mr'; allowed: twin")
        return make_mr_plant(job.bridge_parameters, job.device, job.shaker, job.settings, controller, locked=locked)
    damper = DAMPER_MODELS[job.damper](residual_force=job.residual_force)
    if job.plant == "modal":
        return ModalPlant(job.bridge_parameters, job.device, job.settings, controller, damper, locked=locked)
    return TwinPlant(job.bridge_parameters, job.device, job.shaker, job.settings, controller, damper, locked=locked)


def build_plant(scenario, *, energy: bool = False, controller=None, damper=None):
    """Returns the MuJoCo TwinPlant of the scenario (controller and damper from the scenario unless given),
    with the modal mass schedule when the bridge has added mass.

    With a current-driven damper (``[damper] model = "mr"``) the scenario's force law is wrapped in the
    experiments' force tracking (:class:`controllers.force_tracking.ForceTrackingController`: inverse Bingham
    feed-forward, load-cell feedback, demagnetising pulse) and the sensors of :func:`make_sensors` sit
    between the twin and the controller, as in ``twin frf --damper mr``.
    """
    damper = damper if damper is not None else scenarios.make_damper(scenario)
    if controller is None:
        controller = scenarios.make_controller(scenario)
        if getattr(damper, "command_kind", "force") == "current":
            controller = ForceTrackingController(controller, bingham_model(),
                                                 sample_period=scenario.settings.control_period,
                                                 residual_force=TRACKING_RESIDUAL_FORCE)
    schedule = scenario.modal_mass if scenario.added_mass is not None else None
    return TwinPlant(scenario.bridge, scenario.device, scenario.shaker, scenario.settings, controller, damper,
                     locked=scenario.locked, energy=energy, modal_mass_schedule=schedule,
                     sensors=scenarios.make_sensors(scenario))
