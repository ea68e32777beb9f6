"""Exception types for user errors.

Every error a user can cause (a bad design parameter, a malformed data file, an
unknown model name, a simulation that blew up) is one of these. The CLI turns
them into a single line on stderr and exit code 2; any other exception is a bug.
"""

from __future__ import annotations


class ContinuumLabError(Exception):
    """Base class of every user-facing error; its message is one readable line."""


class DesignError(ContinuumLabError, ValueError):
    """A robot design parameter is out of range or inconsistent."""


class CommandError(ContinuumLabError, ValueError):
    """A tendon command or target has the wrong shape, NaN, or is out of range."""


class SimulationError(ContinuumLabError, RuntimeError):
    """MuJoCo blew up (warnings, NaN, silent reset): no plausible number is returned."""


class DatasetError(ContinuumLabError, ValueError):
    """A data file or table is malformed; the message names the file, row and column."""


class ModelError(ContinuumLabError, ValueError):
    """Unknown model name, unfitted model, or a model file that fails to load."""


class OutputError(ContinuumLabError, OSError):
    """An output path cannot be written (a folder where a file should go, a file in
    the way of a folder, no permission)."""


class ResultFileError(ContinuumLabError, ValueError):
    """A saved result file (``data/summary.json``, ``robot_poses.json``, ...) is missing,
    damaged, edited into something else, or of another schema version."""


class HardwareError(ContinuumLabError, RuntimeError):
    """A servo or tracker did not answer, answered wrongly, or a safety limit stopped the
    robot; the message names the device (port, id, address) and what to check."""
