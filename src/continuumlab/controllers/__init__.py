"""continuumlab.controllers: target angles (n, 2) in degrees -> tendon commands (n, 3) in mm."""

from continuumlab.controllers.base import Controller
from continuumlab.controllers.decoupled import DecoupledTransferFunction

__all__ = ["Controller", "DecoupledTransferFunction"]
