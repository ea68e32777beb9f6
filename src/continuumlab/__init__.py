"""continuumlab: model-free control of tendon-driven continuum robots.

Simulate the robot in MuJoCo, validate the paper's decoupled transfer function,
collect (yaw, pitch) -> tendon-length data, compare learning models, identify
closed-form transfer functions and feed them back into the robot.
"""

from continuumlab.errors import ContinuumLabError

__version__ = "0.1.0"

__all__ = ["ContinuumLabError", "__version__"]
