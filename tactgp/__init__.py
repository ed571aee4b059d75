"""tactgp: tactile active perception with Gaussian processes.

An open implementation of Kaboli, Yao, Feng & Cheng, "Tactile-based active object
discrimination and target object search in an unknown workspace", Autonomous Robots
(2018), DOI 10.1007/s10514-018-9707-8: active workspace exploration, physical property
perception, active object learning and active recognition, on a simulated UR10 with a
3-finger gripper in MuJoCo.
"""

from __future__ import annotations

__version__ = "0.1.0"
