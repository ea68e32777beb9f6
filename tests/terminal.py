"""The signal state of a command started at a terminal, for the tests that press Ctrl-C.

A test process can hold SIGINT ignored or blocked (started in the background, or left
so by a library a test ran in-process), and a child inherits both across exec: the
Ctrl-C those tests send would then never reach the command. ``preexec_fn=from_a_terminal``
starts the command as a shell at a terminal would: SIGINT handled by default, unblocked.
"""

from __future__ import annotations

import signal


def from_a_terminal() -> None:
    """``subprocess.Popen(preexec_fn=...)``: SIGINT at its default and unblocked."""
    signal.signal(signal.SIGINT, signal.SIG_DFL)
    signal.pthread_sigmask(signal.SIG_UNBLOCK, {signal.SIGINT})
