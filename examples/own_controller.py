"""Plug your own MR-STMD control law into the twin through its dm_env environment.

The law below is an on-off ("bang-bang") semi-active damper: the damper is switched to high viscous
damping while the mass moves away from its centre (x_d xdot_d > 0) and to low damping while it
returns. It sees only the sensors a real controller has (x_d, xdot_d); the ideal damper then clips
any active part (eq. 7) and adds the residual force F0 (eq. 8).

Run: ``python examples/own_controller.py`` (about 15 s: six 15 s episodes on the MuJoCo twin, the agent
acting every 5 ms, ``control_decimation=5``).
Prints the steady amplitude ratio X1 k1 / Fw (eq. 27), recovered from the reward, beside the passive
TMD with Den Hartog's damping at the same frequency.
"""

import math
import os

os.environ.setdefault("MUJOCO_GL", "disable")  # no rendering; set before dm_control/mujoco imports

import numpy as np  # noqa: E402

from twin.env import make  # noqa: E402
from twin.plant.parameters import TmdParameters, den_hartog_damping  # noqa: E402

DEN_HARTOG = den_hartog_damping(TmdParameters())  # c2 = 77.7 N s/m for the prototype


def on_off_damper(observation, high=2.0 * DEN_HARTOG, low=0.3 * DEN_HARTOG):
    """Desired damper force [N]: high damping moving outwards, low damping moving back."""
    velocity = observation["stroke_velocity"]
    outwards = observation["stroke"] * velocity > 0
    return np.array([(high if outwards else low) * velocity])


def passive_tmd(observation):
    """The paper's passive reference: f = c2 xdot_d."""
    return np.array([DEN_HARTOG * observation["stroke_velocity"]])


def steady_amplitude_ratio(policy, frequency_hz, duration=15.0, window=6.0):
    """Runs one episode; returns sqrt(-mean reward) over about the last ``window`` seconds, rounded to
    whole excitation periods: the amplitude ratio X1 k1 / Fw of eq. (27)."""
    env = make(frequency_hz=frequency_hz, episode_duration=duration, control_decimation=5, max_force=200.0)
    timestep, rewards = env.reset(), []
    while not timestep.last():
        timestep = env.step(policy(timestep.observation))
        rewards.append(timestep.reward)
    steps = int(round(round(window * frequency_hz) / frequency_hz / env.step_duration))
    return math.sqrt(-np.mean(rewards[-steps:]))


if __name__ == "__main__":
    print("f [Hz]   passive TMD   on-off law   (X1 k1 / Fw, eq. 27)")
    for f in (2.95, 3.15, 3.30):
        print(f"{f:5.2f}   {steady_amplitude_ratio(passive_tmd, f):10.2f}   {steady_amplitude_ratio(on_off_damper, f):10.2f}")
