"""Zenoh over mutual TLS: what a session needs to encrypt its links and admit only members.

The HMAC tags (`swarm.net.auth`) stop an outsider from forging or replaying
a message, and `--zenoh-auth` (`swarm.net.transport_auth`) from opening a
transport, but both leave the traffic readable on the wire: an eavesdropper
learns every AUV's position and the leader's plan, which is exactly what a
hunted target would want. Over `tls/` endpoints with these settings every
link is encrypted, and both ends must present a certificate signed by the
swarm's own CA (mTLS), so holding such a certificate is what membership
means at the transport (`swarm tls` makes the CA and one certificate per
host: `swarm.ops.certs`).

Names are not checked (`verify_name_on_connect` off): peers reach each other
at whatever address gossip reports, unknown when the certificates are made,
and every member is trusted alike anyway, as with the shared key. Only TLS
links are accepted or opened (`transport/link/protocols`), so a plain `tcp/`
connection is refused instead of downgrading the mesh.

A node's TLS directory holds `ca.pem` (the swarm's CA certificate),
`cert.pem` and `key.pem` (its own certificate and private key, mode 0600).
"""

from __future__ import annotations

import os
import stat
from collections.abc import Iterable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

CA_FILE, CERT_FILE, KEY_FILE = "ca.pem", "cert.pem", "key.pem"
SCHEME = "tls/"


class TlsError(ValueError):
    """A TLS directory or endpoint that cannot work: the message says what to change."""


@dataclass(frozen=True)
class TlsFiles:
    """One node's CA certificate, certificate and private key (absolute paths)."""

    ca: Path
    cert: Path
    key: Path

    @classmethod
    def from_dir(cls, folder: str | os.PathLike[str]) -> TlsFiles:
        """The files of a node's TLS directory, checked: present, and the key private."""
        root = Path(folder).expanduser().resolve()
        if not root.is_dir():
            raise TlsError(f"--tls {folder}: not a directory (make one with `swarm tls`)")
        files = cls(root / CA_FILE, root / CERT_FILE, root / KEY_FILE)
        missing = [p.name for p in (files.ca, files.cert, files.key) if not p.is_file()]
        if missing:
            raise TlsError(f"--tls {folder}: missing {', '.join(missing)} (made by `swarm tls`)")
        mode = stat.S_IMODE(files.key.stat().st_mode)
        if mode & 0o077:
            raise TlsError(
                f"--tls {folder}: {KEY_FILE} is readable by others (mode {mode:o});"
                f" chmod 600 {files.key}"
            )
        return files

    def zenoh_settings(self) -> dict[str, Any]:
        """`transport/link/tls`: one certificate both ways, mutual authentication on."""
        cert, key = str(self.cert), str(self.key)
        return {
            "root_ca_certificate": str(self.ca),
            "listen_certificate": cert,
            "listen_private_key": key,
            "connect_certificate": cert,
            "connect_private_key": key,
            "enable_mtls": True,
            "verify_name_on_connect": False,
            "close_link_on_expiration": True,
        }


def check_endpoints(endpoints: Iterable[str], tls: bool) -> None:
    """With TLS every endpoint must be `tls/...`; without it, none may be."""
    eps = list(endpoints)
    if tls:
        plain = [e for e in eps if not e.startswith(SCHEME)]
        if plain:
            raise TlsError(
                f"with --tls every endpoint must be {SCHEME}HOST:PORT; got {', '.join(plain)}"
            )
    else:
        secure = [e for e in eps if e.startswith(SCHEME)]
        if secure:
            raise TlsError(f"{', '.join(secure)}: a {SCHEME} endpoint needs --tls DIR")


__all__ = ["CA_FILE", "CERT_FILE", "KEY_FILE", "TlsError", "TlsFiles", "check_endpoints"]
