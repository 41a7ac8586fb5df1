"""The Dask scheduler a study runs on: an address or a scheduler file, checked before any work.

``--dask-scheduler`` takes what a Dask user has at hand:

- an address, ``tcp://HOST:PORT`` (or ``HOST:PORT``, ``tls://``, ``ws://``, ``wss://``): what
  ``dask scheduler`` prints as "Scheduler at: ..." (port 8786 by default);
- a scheduler file, the JSON that ``dask scheduler --scheduler-file FILE`` (and dask-jobqueue,
  dask-mpi) writes, whose ``"address"`` is used.

A malformed address, an ``http://`` address (that is the dashboard, port 8787, not the
scheduler), a missing port or an unreadable file is one :class:`~rfp_sim.errors.RfpSimError`
naming the input — no network is touched for that.

Dask is imported only when a scheduler address is checked: local studies never load it.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import NamedTuple

from rfp_sim.errors import RfpSimError

#: What a study waits for the scheduler to answer before it gives up [s]: long enough for a
#: scheduler on the same network, short enough that a wrong or closed port fails at once.
DEFAULT_CONNECT_TIMEOUT_S = 5.0

_HINT = "give tcp://HOST:PORT (dask scheduler prints it; port 8786 by default) or a scheduler file"
_PORTED_SCHEMES = ("tcp", "tls", "ws", "wss")


class SchedulerAddress(NamedTuple):
    """``address`` to connect to, and ``source``: how the user gave it (for messages)."""

    address: str
    source: str


def scheduler_address(text: str) -> SchedulerAddress:
    """The address in ``text``: an address, or the ``"address"`` of a scheduler file."""
    text = text.strip()
    if not text:
        raise RfpSimError(f"--dask-scheduler: empty; {_HINT}")
    if "://" not in text and Path(text).is_file():
        address = check_address(_from_file(Path(text)), f"in {text}")
        return SchedulerAddress(address, f"{address} (from {text})")
    if "://" not in text and text.endswith(".json"):
        raise RfpSimError(f"--dask-scheduler {text}: no such scheduler file")
    return SchedulerAddress(check_address(text, ""), text)


def _from_file(path: Path) -> str:
    """The ``"address"`` of a scheduler file."""
    try:
        info = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, ValueError) as e:
        raise RfpSimError(f"--dask-scheduler {path}: cannot read it as a scheduler file "
                          f"({e})") from e
    address = info.get("address") if isinstance(info, dict) else None
    if not isinstance(address, str) or not address:
        raise RfpSimError(f"--dask-scheduler {path}: no \"address\" in it; is it the file "
                          "written by dask scheduler --scheduler-file?")
    return address


def check_address(address: str, where: str) -> str:
    """``address`` if Dask can connect to it (scheme known, host and port given), else
    :class:`RfpSimError`. ``where`` says where the address came from (``in FILE``)."""
    from distributed.comm import parse_address
    from distributed.comm.addressing import parse_host_port
    from distributed.comm.registry import get_backend

    label = f"--dask-scheduler {address}" + (f" ({where})" if where else "")
    scheme = address.split("://", 1)[0].lower() if "://" in address else "tcp"
    if scheme in ("http", "https"):
        raise RfpSimError(f"{label}: an {scheme}:// address is the dashboard, not the "
                          f"scheduler; {_HINT}")
    try:
        scheme, location = parse_address(address, strict=False)
        get_backend(scheme)
        if scheme in _PORTED_SCHEMES:
            host, port = parse_host_port(location)
            if not host:
                raise ValueError("no host")
            if not 0 < int(port) < 65536:
                raise ValueError(f"port {port} is not in 1..65535")
    except (ValueError, TypeError) as e:
        reason = str(e).split(";")[0]
        raise RfpSimError(f"{label}: not a scheduler address ({reason}); {_HINT}") from None
    return address
