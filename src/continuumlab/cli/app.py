"""The Typer app of the ``continuumlab`` command and what its commands share.

:func:`main` is the one place that decides what a user sees when a command
stops early: a user error (:class:`~continuumlab.errors.ContinuumLabError`, or a
usage error of Click's) is one line ``error: ...`` and exit code 2; Ctrl-C is one
line (``interrupted; rerun to resume`` for the commands that keep their finished
work) and exit code 130; SIGTERM (what ``timeout``, ``kill`` and batch schedulers
send) is handled the same way, with exit code 143: staging folders are removed,
finished work is kept for a rerun; anything else is a bug, one line ``internal error: ...``
with a hint and exit code 1. A traceback is shown only with
``CONTINUUMLAB_DEBUG=1``.
"""

from __future__ import annotations

import contextlib
import errno
import os
import signal
import sys
import traceback
from collections.abc import Iterator, Sequence
from pathlib import Path
from typing import Any, NoReturn

import typer
from typer.core import TyperGroup

from continuumlab.errors import ContinuumLabError

#: Environment variable that makes :func:`main` print the traceback of any error.
DEBUG_VAR = "CONTINUUMLAB_DEBUG"
#: Commands that keep their finished work when interrupted and continue on a rerun
#: (collect's checkpoint chunks, run's finished stages).
RESUMABLE = frozenset({"collect", "run"})
#: Exit codes: a user error, a bug, Ctrl-C (128 + SIGINT, what shells report), SIGTERM.
EXIT_USER, EXIT_BUG, EXIT_INTERRUPTED, EXIT_TERMINATED = 2, 1, 130, 128 + signal.SIGTERM
#: Longest message printed: a bad value can be megabytes long; the line stays readable.
MAX_MESSAGE = 2000
#: OSErrors that come from the machine (full disk, read-only folder), not from a bug.
_ENVIRONMENT_ERRNOS = frozenset(
    {errno.ENOSPC, errno.EDQUOT, errno.EROFS, errno.EACCES, errno.EPERM, errno.ENAMETOOLONG}
)


class Terminated(KeyboardInterrupt):
    """SIGTERM arrived: raised in the main thread by :func:`main`'s handler, so that
    everything a Ctrl-C unwinds (staging folders, worker pools, checkpoints) unwinds
    the same way."""


class Interrupted(Exception):
    """Ctrl-C (or SIGTERM: ``terminated``) inside the command ``command`` (raised past
    Click, which would print a blank line and "Aborted!")."""

    def __init__(self, command: str, terminated: bool = False) -> None:
        super().__init__(command)
        self.command = command
        self.terminated = terminated


class _Group(TyperGroup):
    """The app's group: a Ctrl-C inside a command leaves as :class:`Interrupted`."""

    def invoke(self, ctx: Any) -> Any:
        try:
            return super().invoke(ctx)
        except KeyboardInterrupt as exc:
            terminated = isinstance(exc, Terminated)
            raise Interrupted(ctx.invoked_subcommand or "", terminated) from None
        except Exception as exc:
            interrupt = _wrapped_interrupt(exc)
            if interrupt is None:
                raise
            terminated = isinstance(interrupt, Terminated)
            raise Interrupted(ctx.invoked_subcommand or "", terminated) from None


def _wrapped_interrupt(exc: BaseException) -> KeyboardInterrupt | None:
    """The Ctrl-C (or SIGTERM) that ``exc`` wraps, if any.

    Python 3.11 wraps an exception raised while a class is created (in
    ``__set_name__``) into a RuntimeError: a Ctrl-C that lands while a library is
    first imported (names load on first use) arrives that way, and is still a Ctrl-C.
    """
    seen: set[int] = set()
    cause: BaseException | None = exc.__cause__
    while cause is not None and id(cause) not in seen:
        if isinstance(cause, KeyboardInterrupt):
            return cause
        seen.add(id(cause))
        cause = cause.__cause__
    return None


def _on_sigterm(signum: int, frame: Any) -> None:
    # once is enough: a second SIGTERM while unwinding must not cut the clean-up short
    signal.signal(signal.SIGTERM, signal.SIG_IGN)
    raise Terminated()


app = typer.Typer(
    name="continuumlab",
    cls=_Group,
    help="Tendon-driven continuum robots: simulate, validate, collect, learn.",
    no_args_is_help=True,
    add_completion=False,
    pretty_exceptions_enable=False,
    # help texts carry units in brackets ("[deg]"); they are not Rich markup
    rich_markup_mode=None,
)


@app.callback()
def _root() -> None:
    """Tendon-driven continuum robots: simulate, validate, collect, learn."""


def one_line(message: object) -> str:
    """``message`` on one line (newlines folded), cut to :data:`MAX_MESSAGE` characters.

    Examples
    --------
    >>> one_line("bad value\\n  in row 3")
    'bad value in row 3'
    """
    text = " ".join(str(message).split())
    if len(text) > MAX_MESSAGE:
        text = text[: MAX_MESSAGE - 30] + f"… ({len(text):,} characters)"
    return text


def fail(message: str) -> typer.Exit:
    """Print one line on stderr and return the exit-2 exception to raise."""
    typer.echo(f"error: {one_line(message)}", err=True)
    return typer.Exit(code=EXIT_USER)


def run_cli(argv: Sequence[str] | None = None) -> int:
    """Run the command line ``argv`` (default ``sys.argv[1:]``); its exit code.

    Every way out of a command is decided here (see the module's docstring);
    what a user sees on stderr is at most one line, unless ``CONTINUUMLAB_DEBUG``
    is set, which adds the traceback.
    """
    debug = os.environ.get(DEBUG_VAR, "").strip().lower() not in ("", "0", "false", "no")
    try:
        code = app(args=None if argv is None else list(argv), prog_name="continuumlab",
                   standalone_mode=False)  # fmt: skip
        return code if isinstance(code, int) else 0
    except ContinuumLabError as exc:
        _debug(debug)
        _say(f"error: {one_line(exc)}")
        return EXIT_USER
    except (Interrupted, KeyboardInterrupt, typer.Abort) as exc:
        _debug(debug)
        command = exc.command if isinstance(exc, Interrupted) else ""
        terminated = isinstance(exc, Terminated) or getattr(exc, "terminated", False)
        word = "terminated" if terminated else "interrupted"
        _say(f"{word}; rerun to resume" if command in RESUMABLE else word)
        return EXIT_TERMINATED if terminated else EXIT_INTERRUPTED
    except SystemExit as exc:
        return exc.code if isinstance(exc.code, int) else (0 if exc.code is None else 1)
    except BrokenPipeError:
        # `continuumlab --help | head`: the reader left; nothing more to say to it.
        try:
            with open(os.devnull, "w") as devnull:
                os.dup2(devnull.fileno(), sys.stdout.fileno())
        except (OSError, ValueError):  # stdout is not a file (captured): nothing to quiet
            pass
        return EXIT_BUG
    except OSError as exc:
        _debug(debug)
        if exc.errno not in _ENVIRONMENT_ERRNOS:
            return _internal(exc)
        where = f"{exc.filename}: " if exc.filename else ""
        _say(f"error: {one_line(where + (exc.strerror or str(exc)))}")
        return EXIT_USER
    except Exception as exc:
        _debug(debug)
        if _is_usage_error(exc):
            return _usage_error(exc)
        return _internal(exc)


#: The warnings filter (``PYTHONWARNINGS``) that quiets loky's resource tracker.
TRACKER_QUIET = "ignore:resource_tracker:UserWarning:joblib.externals.loky.backend.resource_tracker"


def main(argv: Sequence[str] | None = None) -> NoReturn:
    """Entry point of the ``continuumlab`` script: :func:`run_cli`, then exit with its code."""
    # Figures are files: no window, unless the user chose a backend.
    os.environ.setdefault("MPLBACKEND", "Agg")
    # loky's resource tracker (a process of its own, started with this environment)
    # warns at exit about the semaphores of a pool that Ctrl-C or SIGTERM stopped, and
    # then cleans them up itself: two more lines after the one-line "terminated".
    os.environ["PYTHONWARNINGS"] = ",".join(
        w for w in (os.environ.get("PYTHONWARNINGS", ""), TRACKER_QUIET) if w
    )
    # SIGTERM as Ctrl-C (unless the parent chose to ignore it, as nohup does for SIGHUP)
    if signal.getsignal(signal.SIGTERM) is signal.SIG_DFL:
        signal.signal(signal.SIGTERM, _on_sigterm)
    try:
        code = run_cli(argv)
    except Terminated:  # while the first interruption was being handled
        code = EXIT_TERMINATED
    except KeyboardInterrupt:  # a second Ctrl-C while the first one was being handled
        code = EXIT_INTERRUPTED
    if code in (EXIT_INTERRUPTED, EXIT_TERMINATED):
        # Said and cleaned up. A second Ctrl-C (or SIGTERM) while the interpreter shuts
        # down (a Dask cluster closing) ends it at once with the same status, rather
        # than a KeyboardInterrupt replacing the exit (status -2, seen in CI).
        def _force_exit(signum: int, frame: Any) -> None:
            os._exit(code)

        signal.signal(signal.SIGINT, _force_exit)
        signal.signal(signal.SIGTERM, _force_exit)
    sys.exit(code)


def _say(line: str) -> None:
    typer.echo(line, err=True)


def _debug(debug: bool) -> None:
    """With CONTINUUMLAB_DEBUG set: the traceback of the error being handled, on stderr."""
    if debug:
        traceback.print_exc(file=sys.stderr)


def _is_usage_error(exc: BaseException) -> bool:
    """Click's own errors (a bad option value, an unknown option, a missing argument).

    Typer ships its own copy of Click whose exception classes are not public; what
    they share, and nothing else raised here has, is ``format_message`` and an
    integer ``exit_code``.
    """
    return callable(getattr(exc, "format_message", None)) and isinstance(
        getattr(exc, "exit_code", None), int
    )


def _usage_error(exc: Any) -> int:
    """One line for a usage error, with the command whose --help explains it."""
    if type(exc).__name__ == "NoArgsIsHelpError":  # `continuumlab` alone: the help
        exc.show()
        return int(exc.exit_code)
    ctx = getattr(exc, "ctx", None)
    path = getattr(ctx, "command_path", "") or "continuumlab"
    _say(f"error: {one_line(exc.format_message())} (see '{path} --help')")
    return EXIT_USER


def _internal(exc: BaseException) -> int:
    _say(
        f"internal error: {type(exc).__name__}: {one_line(exc)} — this is a bug; rerun with "
        f"{DEBUG_VAR}=1 for the traceback and report it"
    )
    return EXIT_BUG


ROBOT_HELP = (
    "JSON file of design parameters (write one with 'continuumlab design'); replaces --preset."
)
SEGMENTS_HELP = "Number of segments N (1 to 8); default: the design's own (4 for the presets)."
SCHEDULER_HELP = (
    "Run on Dask: tcp://HOST:PORT of an existing scheduler, or 'local' for a LocalCluster of "
    "--workers processes on 127.0.0.1 (needs pip install 'continuumlab[distributed]')."
)


def robot_design(preset: str, robot: str, segments: int | None = None):
    """The robot of a command: a preset or the user's design file, N replaced if given."""
    from continuumlab.robot.design import RobotDesign

    design = RobotDesign.load(robot) if robot else RobotDesign.preset(preset)
    return design if segments is None else design.replace(segments=segments)


GROUPS_HELP = (
    "Column whose equal values mark repeats of one target (numbers or labels). Default: "
    "target_id when present, else repeats are found from the data (inputs within an "
    "estimated tolerance, or identical commands on a grid)."
)
ORDER_HELP = (
    "Recording-order columns, comma-separated: the last is the position along a recording "
    "(step or timestamp), any before it name the recording, e.g. trajectory,step. Default: "
    "trajectory,step or timestamp when present. The RNN reads its history along it."
)
DIRECTION_HELP = (
    "inverse: learn commands from poses (the controller: alpha,beta -> L1,L2,L3); forward: "
    "learn poses from commands (a model of the robot: L1,L2,L3 -> alpha,beta). Sets the "
    "default --inputs/--outputs; explicit ones win."
)
#: What --inputs/--outputs not given mean where --direction sets them (``default_text``
#: of :func:`continuumlab.cli.options.option`).
INPUTS_DEFAULT = "by --direction, alpha,beta (inverse) or L1,L2,L3 (forward)"
OUTPUTS_DEFAULT = "by --direction, L1,L2,L3 (inverse) or alpha,beta (forward)"
UNITS_HELP = "one unit for all columns or one per column, comma-separated (default: from names)"
DIRECTIONS = {"inverse": (["alpha", "beta"], ["L1", "L2", "L3"]),
              "forward": (["L1", "L2", "L3"], ["alpha", "beta"])}  # fmt: skip


def column_list(option: str, text: str, example: str = "alpha,beta") -> list[str]:
    """``"alpha, beta"`` -> ``["alpha", "beta"]`` for an option of one comma-separated
    text (``--order``); empty or repeated names are an error
    (:func:`continuumlab.cli.options.list_option`, which list options use)."""
    from continuumlab.cli.options import list_option

    names = list_option(option, [text], example=example, what="a column")
    assert names is not None  # a text, even empty, is a value
    return names


def check_shared_options(
    *, seed: int | None = None, workers: int | None = None, scheduler: str | None = None
) -> None:
    """The options many commands share, checked before any work: --seed, --workers and
    --scheduler (None: not given; an empty value is refused).

    Raises
    ------
    ContinuumLabError
        A seed outside 0..2**31 - 1, or a worker count outside what this machine
        can run (local processes) or any cluster (with ``--scheduler ADDRESS``).
    """
    from continuumlab.parallel import check_workers, parse_scheduler
    from continuumlab.validation import check_seed

    if seed is not None:
        check_seed(seed, "--seed")
    if scheduler is not None:
        parse_scheduler(scheduler)
    if workers is not None:
        check_workers(workers, name="--workers", local=scheduler in (None, "local"))


@contextlib.contextmanager
def user_errors() -> Iterator[None]:
    """Inside a command: a ContinuumLabError of the block becomes :func:`fail`'s line and
    exit code 2 right there (as the command's own checks do), also under ``CliRunner``."""
    try:
        yield
    except ContinuumLabError as exc:
        raise fail(str(exc)) from None


def refuse_existing(path: Path, force: bool, option: str = "-o") -> None:
    """Refuse to replace an existing file at ``path`` unless ``--force`` was given.

    Raises
    ------
    ContinuumLabError
        ``path`` exists and ``force`` is false (the message says to pass --force).
    OutputError
        ``path`` could never be written: a name too long, a folder, a symbolic
        link, a device, fifo or socket (even with ``--force``).
    """
    from continuumlab.io import check_output_file

    check_output_file(path, create=False)
    if not force and (path.exists() or path.is_symlink()):
        raise ContinuumLabError(f"{option} {path}: the file exists; pass --force to overwrite it")
