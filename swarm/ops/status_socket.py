"""The launcher's status socket: the latest swarm status, at once, to whoever connects.

The launcher's monitor hears every node's status all the time, so `swarm status`
need not open a Zenoh session and listen for a second: it connects to a Unix
socket in the swarm's run directory and reads one JSON object (then end of
file). Nothing is read from the client, so there is no request to parse.

The socket is as private as the swarm's key: it is bound only inside the run
directory, which must be ours and mode 0700, with mode 0600 from the start
(umask), and removed on exit. This module imports neither asyncio nor Zenoh
at load: the client's side is plain blocking `socket`, so the fast path of
`swarm status` stays fast.
"""

from __future__ import annotations

import contextlib
import json
import os
import socket
import stat
from collections.abc import Callable
from pathlib import Path
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    import asyncio

SOCKET_NAME = "status.sock"
READ_TIMEOUT_S = 1.0
MAX_BYTES = 1 << 22  # a status of many nodes is a few kB; refuse anything absurd


def socket_path(run_dir: Path) -> Path:
    return run_dir / SOCKET_NAME


def read_status(path: str | Path, timeout: float = READ_TIMEOUT_S) -> dict[str, Any] | None:
    """The status object the launcher serves at `path`, or None if nothing answers there."""
    try:
        with socket.socket(socket.AF_UNIX, socket.SOCK_STREAM) as s:
            s.settimeout(timeout)
            s.connect(str(path))
            chunks, size = [], 0
            while size <= MAX_BYTES:
                data = s.recv(65536)
                if not data:
                    break
                chunks.append(data)
                size += len(data)
            else:
                return None
        obj = json.loads(b"".join(chunks))
    except (OSError, ValueError):
        return None
    return obj if isinstance(obj, dict) else None


def _private_dir(d: Path) -> None:
    st = os.lstat(d)
    if not stat.S_ISDIR(st.st_mode) or st.st_uid != os.getuid() or st.st_mode & 0o077:
        raise OSError(f"{d}: not a private directory of ours (mode 0700)")


def bind_private(path: Path) -> socket.socket:
    """A listening Unix socket at `path`, mode 0600, in a private directory.

    A stale socket of an earlier launch of the same name is replaced; anything
    else at that path is left alone and refused.
    """
    _private_dir(path.parent)
    with contextlib.suppress(FileNotFoundError):
        if not stat.S_ISSOCK(os.lstat(path).st_mode):
            raise OSError(f"{path} exists and is not a socket")
        os.unlink(path)
    sock = socket.socket(socket.AF_UNIX, socket.SOCK_STREAM)
    try:
        old = os.umask(0o177)
        try:
            sock.bind(str(path))
        finally:
            os.umask(old)
        sock.listen(16)
        sock.setblocking(False)
    except OSError:
        sock.close()
        raise
    return sock


class StatusServer:
    """Serves `snapshot()` as one JSON object per connection on the launcher's event loop."""

    def __init__(self, path: Path, snapshot: Callable[[], dict[str, Any]]) -> None:
        self.path = path
        self.snapshot = snapshot
        self._server: asyncio.AbstractServer | None = None
        self._ino: int | None = None

    async def start(self) -> None:
        """Bind and serve; OSError if the socket cannot be made (then clients fall back)."""
        import asyncio

        sock = bind_private(self.path)
        self._ino = os.lstat(self.path).st_ino
        self._server = await asyncio.start_unix_server(self._serve, sock=sock)

    async def _serve(self, reader: asyncio.StreamReader, writer: asyncio.StreamWriter) -> None:
        try:
            writer.write(json.dumps(self.snapshot()).encode() + b"\n")
            await writer.drain()
        except (ConnectionError, OSError):
            pass
        finally:
            writer.close()
            with contextlib.suppress(ConnectionError, OSError):
                await writer.wait_closed()

    async def close(self) -> None:
        """Stop serving and remove the socket (only ours: not one a later launch bound)."""
        if self._server is not None:
            self._server.close()
            with contextlib.suppress(Exception):
                await self._server.wait_closed()
            self._server = None
        with contextlib.suppress(OSError):
            if self._ino is not None and os.lstat(self.path).st_ino == self._ino:
                os.unlink(self.path)
        self._ino = None
