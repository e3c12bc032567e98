"""Zenoh transport authentication (user and password), derived from the swarm's key.

The HMAC tags (`swarm.net.auth`) decide which messages count; they cannot stop
an outsider from joining the mesh, flooding it, or reading it. For swarms
spread over hosts through a router, Zenoh's own user/password authentication
(`transport/auth/usrpwd`) also keeps sessions without the credentials from
opening a transport at all. The credentials come from the swarm's key (an
HMAC of a fixed label), so a swarm has one secret to hand out, and the
password, which Zenoh keeps in a plain dictionary file, does not reveal the
key. Zenoh reads that file once, when the session opens, so it lives only in a
private temporary directory for the duration of `zenoh.open`.

This is authentication, not encryption: traffic is still readable on the wire
unless the endpoints use TLS (`tls/` endpoints and certificates, see Zenoh's
documentation).
"""

from __future__ import annotations

import hashlib
import hmac
import os
import shutil
import tempfile
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any

USER = "auv-swarm"
_LABEL = b"auv-swarm zenoh usrpwd v1"


def transport_password(key: bytes) -> str:
    """The Zenoh password of every member of the swarm keyed with `key`."""
    return hmac.new(key, _LABEL, hashlib.sha256).hexdigest()


@contextmanager
def usrpwd_settings(key: bytes) -> Iterator[dict[str, Any]]:
    """The `transport/auth/usrpwd` settings for `key`, valid inside the block.

    A node both connects (user and password) and accepts connections (the
    dictionary of allowed credentials); the dictionary file is 0600 in a 0700
    directory and removed when the block ends.
    """
    password = transport_password(key)
    folder = Path(tempfile.mkdtemp(prefix="auv-swarm-usrpwd-"))  # mode 0700
    try:
        path = folder / "credentials.txt"
        fd = os.open(path, os.O_WRONLY | os.O_CREAT | os.O_EXCL | os.O_NOFOLLOW, 0o600)
        with os.fdopen(fd, "w") as f:
            f.write(f"{USER}:{password}\n")
        yield {"user": USER, "password": password, "dictionary_file": str(path)}
    finally:
        shutil.rmtree(folder, ignore_errors=True)
