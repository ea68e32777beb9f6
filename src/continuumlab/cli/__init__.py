"""The ``continuumlab`` command line.

One Typer app (:mod:`continuumlab.cli.app`); each stage of the pipeline is one
command, grouped by what it works on: :mod:`~continuumlab.cli.robot`,
:mod:`~continuumlab.cli.data`, :mod:`~continuumlab.cli.learn` and the whole job in
:mod:`~continuumlab.cli.run`. User errors
(:class:`continuumlab.errors.ContinuumLabError`) become one line on stderr and
exit code 2, never a traceback.
"""

from __future__ import annotations

# Importing the command modules registers their commands on the app; --help lists them
# in that order, which is the pipeline's: the robot, data, learning, the whole job.
# isort: off
from continuumlab.cli import robot, data, learn, calibrate, run, hardware  # noqa: F401

# isort: on
from continuumlab.cli.app import app, fail, main
from continuumlab.cli.robot import segment_counts

__all__ = ["app", "fail", "main", "segment_counts"]
