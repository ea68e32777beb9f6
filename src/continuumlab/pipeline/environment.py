"""What a run was computed with: package and dependency versions, Python, cores.

Saved as ``DIR/environment.json`` next to the results, so a figure can be traced
back to the exact software and machine that made it.
"""

from __future__ import annotations

import importlib.metadata as metadata
import os
import platform
import re
import sys
import time
from pathlib import Path
from typing import Any


def environment() -> dict[str, Any]:
    """The versions of continuumlab and of every dependency it declares, and the machine.

    Returns
    -------
    dict
        ``continuumlab`` (version), ``python``, ``platform``, ``cores``
        (``os.cpu_count()``), ``usable_cores`` (the cores this process may run
        on), ``packages`` (name -> installed version, or None if missing),
        ``threads`` (the thread caps in the environment), ``started`` and
        ``load_average`` (1-, 5- and 15-minute load averages when it started;
        every timing in the results also carries the load at its own moment).
    """
    from continuumlab import __version__

    try:
        requires = metadata.requires("continuumlab") or []
    except metadata.PackageNotFoundError:
        requires = []
    names = sorted(
        {re.split(r"[ ;<>=!~\[]", r, maxsplit=1)[0] for r in requires if "extra ==" not in r}
    )
    packages: dict[str, str | None] = {}
    for name in names:
        try:
            packages[name] = metadata.version(name)
        except metadata.PackageNotFoundError:
            packages[name] = None
    usable: int | None
    try:
        usable = len(os.sched_getaffinity(0))
    except AttributeError:  # not on Linux
        usable = os.cpu_count()
    return {
        "continuumlab": __version__,
        "python": sys.version.split()[0],
        "platform": platform.platform(),
        "machine": platform.machine(),
        "cores": os.cpu_count(),
        "usable_cores": usable,
        "threads": {k: os.environ.get(k) for k in ("OMP_NUM_THREADS", "MKL_NUM_THREADS")},
        "packages": packages,
        "started": time.strftime("%Y-%m-%dT%H:%M:%S%z"),
        "load_average": _load_average(),
    }


def _load_average() -> list[float] | None:
    try:
        return [round(v, 2) for v in os.getloadavg()]
    except (AttributeError, OSError):  # not on a Unix
        return None


def write_environment(path: str | os.PathLike[str]) -> Path:
    """Write :func:`environment` as JSON, atomically."""
    from continuumlab.io import jsonable
    from continuumlab.report.run_files import RunEnvironment

    # through its schema, as the report reads it back
    return RunEnvironment.model_validate(jsonable(environment())).save(path)
