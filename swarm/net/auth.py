"""Authenticated envelopes: an HMAC-SHA256 tag under the swarm's key, and replay windows.

The hunted target is an enemy AUV: any process that reaches the mesh may
publish. With a key, every payload is `envelope || boot || counter || tag`:

- `boot` (8 bytes) names one run of the sending process (its start time in ns,
  so a restarted process has a larger one) and `counter` (8 bytes) counts that
  process's publications, whatever its keys or codecs;
- `tag` (32 bytes) is HMAC-SHA256 over everything before it, under the swarm's
  32-byte key.

A receiver drops a payload whose tag does not verify (`bad_tag`), and one whose
(boot, counter) it has seen or that is older than its window for that sender
(`replayed`): per sender it keeps the newest boot and a 256-wide window of
counters below the highest, so reordering by the network is fine and a replay,
of the same run or of an earlier one, is not. Which kinds a sender may send
(`swarm.net.policy`) is checked after decoding. Everything here is the
sender's and the receiver's own bookkeeping: no clock is read but the boot
stamp, taken once.
"""

from __future__ import annotations

import hashlib
import hmac
import os
import secrets
import stat
import struct
import time
from pathlib import Path

KEY_BYTES = 32
TAG_BYTES = 32
TRAILER = struct.Struct(">QQ")  # boot, counter
OVERHEAD = TRAILER.size + TAG_BYTES
WINDOW = 256  # counters below the highest seen that may still arrive (reordering)


class SwarmKeyError(ValueError):
    """A key file that cannot be used; the message names the file and why."""


def generate_key() -> bytes:
    return secrets.token_bytes(KEY_BYTES)


def write_key(path: Path, key: bytes) -> None:
    """Write a new key file readable by its owner only (refuses to overwrite one)."""
    fd = os.open(path, os.O_WRONLY | os.O_CREAT | os.O_EXCL | os.O_NOFOLLOW, 0o600)
    try:
        os.write(fd, key.hex().encode() + b"\n")
    finally:
        os.close(fd)


def read_key(path: Path) -> bytes:
    """The key in `path`: 64 hex digits (a trailing newline is fine), owner-only permissions."""
    try:
        st = os.stat(path)
        text = Path(path).read_text(encoding="ascii").strip()
    except (OSError, UnicodeDecodeError) as e:
        raise SwarmKeyError(f"{path}: cannot read the swarm key: {e}") from e
    if st.st_mode & (stat.S_IRWXG | stat.S_IRWXO):
        raise SwarmKeyError(f"{path}: the swarm key must be readable by its owner only (chmod 600)")
    return parse_key(text, str(path))


def parse_key(text: str, where: str) -> bytes:
    """A key written as 64 hex digits; SwarmKeyError naming `where` otherwise."""
    try:
        key = bytes.fromhex(text.strip())
    except ValueError:
        key = b""
    if len(key) != KEY_BYTES:
        raise SwarmKeyError(f"{where}: expected {2 * KEY_BYTES} hex digits (a 32-byte key)")
    return key


class Sealer:
    """The sending side of one process: one boot stamp and one counter for all its messages."""

    def __init__(self, key: bytes, boot: int | None = None) -> None:
        if len(key) != KEY_BYTES:
            raise ValueError(f"a swarm key has {KEY_BYTES} bytes, got {len(key)}")
        self._mac = hmac.new(key, digestmod=hashlib.sha256)
        self.boot = time.time_ns() if boot is None else boot
        self.counter = 0

    def seal(self, envelope: bytes) -> bytes:
        self.counter += 1
        body = envelope + TRAILER.pack(self.boot, self.counter)
        mac = self._mac.copy()
        mac.update(body)
        return body + mac.digest()


class Verifier:
    """The receiving side: checks tags, and keeps a replay window per sender."""

    def __init__(self, key: bytes) -> None:
        if len(key) != KEY_BYTES:
            raise ValueError(f"a swarm key has {KEY_BYTES} bytes, got {len(key)}")
        self._mac = hmac.new(key, digestmod=hashlib.sha256)
        self._seen: dict[int, tuple[int, int, int]] = {}  # sender -> (boot, highest, bitmap)

    def open(self, payload: bytes) -> tuple[bytes, int, int] | None:
        """(envelope, boot, counter) if the tag verifies, else None. Not yet replay-checked."""
        if len(payload) <= OVERHEAD:
            return None
        body, tag = payload[:-TAG_BYTES], payload[-TAG_BYTES:]
        mac = self._mac.copy()
        mac.update(body)
        if not hmac.compare_digest(mac.digest(), tag):
            return None
        boot, counter = TRAILER.unpack(body[-TRAILER.size :])
        return body[: -TRAILER.size], boot, counter

    def fresh(self, sender: int, boot: int, counter: int) -> bool:
        """Record (boot, counter) for `sender`; False if it is a replay or too old."""
        prev = self._seen.get(sender)
        if prev is None or boot > prev[0]:
            self._seen[sender] = (boot, counter, 1)
            return True
        last_boot, high, bits = prev
        if boot < last_boot:
            return False  # an earlier run of that sender
        if counter > high:
            shift = counter - high
            bits = ((bits << shift) | 1) & ((1 << WINDOW) - 1) if shift < WINDOW else 1
            self._seen[sender] = (boot, counter, bits)
            return True
        back = high - counter
        if back >= WINDOW or bits >> back & 1:
            return False
        self._seen[sender] = (boot, high, bits | 1 << back)
        return True


class SwarmAuth:
    """One process's authentication: its sealer (shared by all its codecs) and the key.

    Each codec of the process seals through the one `Sealer`, so the process has one
    counter, and verifies through a `Verifier` of its own, so each receiving path
    keeps its own replay window.
    """

    def __init__(self, key: bytes, boot: int | None = None) -> None:
        self.key = key
        self.sealer = Sealer(key, boot)

    @classmethod
    def from_file(cls, path: Path) -> SwarmAuth:
        return cls(read_key(path))

    def verifier(self) -> Verifier:
        return Verifier(self.key)
