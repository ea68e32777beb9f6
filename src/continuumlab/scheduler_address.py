"""Dask scheduler addresses, checked before any work, and a probe that a scheduler answers.

``--scheduler`` takes ``local`` or ``tcp://HOST:PORT``; :func:`parse_scheduler`
refuses anything else in one line, and :func:`probe_scheduler` tells a Dask
scheduler from a listener that is not one (an HTTP server, a silent socket)
within a stated time, so that connecting never hangs.
"""

from __future__ import annotations

import ipaddress
import re
import socket
import struct
import time
from typing import Any

from continuumlab.errors import ContinuumLabError

#: Schemes of a scheduler address that work here (tls:// needs certificates, ws://
#: and ucx:// extra packages: none of them is set up by continuumlab).
SCHEMES = ("tcp",)
#: Dask's default scheduler port, used when an address gives none.
DEFAULT_PORT = 8786
_HOST = re.compile(
    r"^(?:[A-Za-z0-9](?:[A-Za-z0-9-]{0,61}[A-Za-z0-9])?\.)*[A-Za-z0-9](?:[A-Za-z0-9-]{0,61}[A-Za-z0-9])?\.?$"
)


def parse_scheduler(address: Any, option: str = "--scheduler") -> tuple[str, int] | None:
    """Check a ``--scheduler`` value before any work: ``None`` for ``"local"``, else (host, port).

    Accepted: ``local``, ``tcp://HOST:PORT``, ``HOST:PORT`` or ``HOST`` (port
    8786); HOST a host name, an IPv4 address or ``[IPv6]``; PORT 1 to 65535.

    Raises
    ------
    ContinuumLabError
        One line naming the option, what is wrong and what is accepted: an empty
        value, blanks or control characters, another scheme, a bad host or port.

    Examples
    --------
    >>> parse_scheduler("tcp://127.0.0.1:8786")
    ('127.0.0.1', 8786)
    >>> parse_scheduler("cluster.lab") is None, parse_scheduler("local") is None
    (False, True)
    """
    usage = "use tcp://HOST:PORT (PORT 1 to 65535) or 'local', or leave the option out"
    if not isinstance(address, str):
        raise ContinuumLabError(f"{option} must be text ({usage}), got {type(address).__name__}")
    if address == "":
        raise ContinuumLabError(f"{option} is empty: {usage}")
    if len(address) > 300 or any(c.isspace() or not c.isprintable() for c in address):
        raise ContinuumLabError(f"{option} {address[:60]!r}: blanks or control characters; {usage}")
    if address == "local":
        return None
    scheme, sep, rest = address.partition("://")
    if not sep:
        scheme, rest = "tcp", address
    if scheme.lower() not in SCHEMES:
        raise ContinuumLabError(
            f"{option} {address}: scheme {scheme}:// is not supported here (only tcp://); {usage}"
        )
    if "/" in rest or "?" in rest or "#" in rest or "@" in rest:
        raise ContinuumLabError(f"{option} {address}: an address has no path or user; {usage}")
    if rest.startswith("["):
        host, bracket, tail = rest[1:].partition("]")
        try:
            ipaddress.IPv6Address(host)
        except ValueError:
            raise ContinuumLabError(
                f"{option} {address}: {host!r} is no IPv6 address; {usage}"
            ) from None
        if not bracket or (tail and not tail.startswith(":")):
            raise ContinuumLabError(f"{option} {address}: write an IPv6 host as [ADDR]:PORT")
        port_text = tail[1:] if tail else None
    else:
        host, colon, port_text_ = rest.rpartition(":")
        if not colon:
            host, port_text_ = rest, ""
        port_text = port_text_ if colon else None
        if not host or not _HOST.match(host):
            raise ContinuumLabError(
                f"{option} {address}: {host!r} is not a host name or address; {usage}"
            )
    if port_text is None:
        return host, DEFAULT_PORT
    if not port_text.isdigit() or not 1 <= int(port_text) <= 65535:
        raise ContinuumLabError(
            f"{option} {address}: port {port_text!r} is not 1 to 65535; {usage}"
        )
    return host, int(port_text)


def probe_scheduler(host: str, port: int, timeout_s: float, address: str = "") -> None:
    """Check that a Dask scheduler listens at (host, port), within ``timeout_s`` in all.

    A Dask scheduler greets every connection at once with a frame whose first
    8 bytes are a little message length; a listener that stays silent (an HTTP
    server waits for a request), closes, or greets otherwise is not one. Without
    this, connecting to such a listener can wait forever.

    Raises
    ------
    ContinuumLabError
        One line: nothing listens, no answer in time, or not a Dask scheduler.
    """
    where = f"--scheduler {address or f'tcp://{host}:{port}'}"
    start = "; start one with 'dask scheduler' and 'dask worker ADDRESS'"
    deadline = time.monotonic() + timeout_s
    try:
        sock = socket.create_connection((host, port), timeout=timeout_s)
    except TimeoutError:
        raise ContinuumLabError(f"{where}: no answer within {timeout_s:g} s{start}") from None
    except OSError as exc:
        raise ContinuumLabError(f"{where}: cannot connect ({exc.strerror or exc}){start}") from None
    with sock:
        greeting = b""
        try:
            while len(greeting) < 8:
                sock.settimeout(max(deadline - time.monotonic(), 0.01))
                chunk = sock.recv(8 - len(greeting))
                if not chunk:
                    raise ContinuumLabError(
                        f"{where}: the listener closed the connection without a Dask greeting: "
                        f"not a Dask scheduler{start}"
                    )
                greeting += chunk
        except TimeoutError:
            raise ContinuumLabError(
                f"{where}: a listener accepted the connection but sent no Dask greeting within "
                f"{timeout_s:g} s: not a Dask scheduler{start}"
            ) from None
        except OSError as exc:
            raise ContinuumLabError(f"{where}: connection failed ({exc.strerror or exc})") from None
    (length,) = struct.unpack("<Q", greeting)
    if not 0 < length < 1 << 24:
        raise ContinuumLabError(
            f"{where}: the listener answered {greeting!r}, not a Dask greeting: "
            f"not a Dask scheduler{start}"
        )
