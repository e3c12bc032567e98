"""`swarm tls`: the swarm's own certificate authority and one certificate per host.

One CA per swarm, kept by whoever runs `swarm tls` (`DIR/ca.key` signs and
never travels), and per host a directory `DIR/NAME` with the CA certificate,
the host's certificate and its private key: the one directory to copy to that
host and hand to `swarm node --tls` or `swarm router --tls`
(`swarm.net.tls`). Running it again on the same DIR reuses the CA, so hosts
can be added later; a host that already has a directory is refused rather
than replaced, since its old key may still be in use.

Keys are ECDSA P-256 (small, fast handshakes, supported by rustls, which
Zenoh uses); certificates carry both server and client authentication, as
every node both listens and connects. Private keys are written 0600 in 0700
directories, through a temporary file renamed into place, so an interrupted
run leaves no half-written key.
"""

from __future__ import annotations

import datetime
import ipaddress
import os
import re
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

from cryptography import x509
from cryptography.hazmat.primitives import hashes, serialization
from cryptography.hazmat.primitives.asymmetric import ec
from cryptography.x509.oid import ExtendedKeyUsageOID, NameOID

from swarm.net.tls import CA_FILE, CERT_FILE, KEY_FILE

CA_KEY_FILE = "ca.key"
BOTH_WAYS = [ExtendedKeyUsageOID.SERVER_AUTH, ExtendedKeyUsageOID.CLIENT_AUTH]  # listen, connect
NAME_RE = re.compile(r"^[A-Za-z0-9][A-Za-z0-9.-]{0,62}$")  # a DNS label-like host name


class CertError(ValueError):
    """Bad input for `swarm tls`: nothing was written for it."""


@dataclass(frozen=True)
class Issued:
    """What one `make_certs` call wrote."""

    ca_created: bool
    hosts: tuple[Path, ...]  # one directory per new host


def _write(path: Path, data: bytes, mode: int) -> None:
    """Write `data` to `path` with `mode`, atomically (temporary file, fsync, rename)."""
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    fd = os.open(tmp, os.O_WRONLY | os.O_CREAT | os.O_EXCL | os.O_NOFOLLOW, mode)
    try:
        with os.fdopen(fd, "wb") as f:
            f.write(data)
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, path)
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise


def check_names(names: Sequence[str]) -> list[str]:
    """Host names as given, checked: DNS-like, unique, at least one."""
    out = [n.strip() for n in names if n.strip()]
    if not out:
        raise CertError("give at least one host name (--names router,world,auv1,...)")
    bad = [n for n in out if not NAME_RE.match(n)]
    if bad:
        raise CertError(f"not a host name: {', '.join(bad)} (letters, digits, '-' and '.')")
    dup = sorted({n for n in out if out.count(n) > 1})
    if dup:
        raise CertError(f"host names given twice: {', '.join(dup)}")
    if CA_KEY_FILE in out or CA_FILE in out:
        raise CertError(f"{CA_KEY_FILE} and {CA_FILE} are the CA's files, not host names")
    return out


def make_certs(
    folder: str | os.PathLike[str],
    names: Sequence[str],
    days: int = 365,
    extra_sans: Sequence[str] = (),
    swarm: str = "auv-swarm",
) -> Issued:
    """Create (or reuse) the CA in `folder` and a certificate directory per new host name.

    Each certificate names its host, localhost and 127.0.0.1, and `extra_sans`
    (IP addresses or DNS names) for the record; Zenoh does not check names here.
    """
    hosts = check_names(names)
    if days < 1:
        raise CertError(f"--days must be at least 1, got {days}")
    sans = list(extra_sans)
    root = Path(folder).expanduser()
    taken = [n for n in hosts if (root / n).exists()]
    if taken:
        verb = "exists" if len(taken) == 1 else "exist"
        raise CertError(
            f"{', '.join(str(root / n) for n in taken)} already {verb}: a host's key may be in"
            " use; remove the directory first to issue it again"
        )
    root.mkdir(mode=0o700, parents=True, exist_ok=True)
    now = datetime.datetime.now(datetime.UTC)
    start = now - datetime.timedelta(minutes=5)  # clocks of other hosts may lag a little
    ca_key_path, ca_cert_path = root / CA_KEY_FILE, root / CA_FILE
    ca_created = not ca_key_path.exists()
    if ca_created:
        if ca_cert_path.exists():
            raise CertError(f"{ca_cert_path} exists without {CA_KEY_FILE}: not a CA to reuse")
        ca_key = ec.generate_private_key(ec.SECP256R1())
        ca_name = x509.Name([x509.NameAttribute(NameOID.COMMON_NAME, f"{swarm} CA")])
        ca_cert = (
            x509.CertificateBuilder()
            .subject_name(ca_name)
            .issuer_name(ca_name)
            .public_key(ca_key.public_key())
            .serial_number(x509.random_serial_number())
            .not_valid_before(start)
            .not_valid_after(now + datetime.timedelta(days=days))
            .add_extension(x509.BasicConstraints(ca=True, path_length=0), critical=True)
            .add_extension(
                x509.KeyUsage(
                    digital_signature=True,
                    content_commitment=False,
                    key_encipherment=False,
                    data_encipherment=False,
                    key_agreement=False,
                    key_cert_sign=True,
                    crl_sign=True,
                    encipher_only=False,
                    decipher_only=False,
                ),
                critical=True,
            )
            .sign(ca_key, hashes.SHA256())
        )
        _write(ca_key_path, _pkcs8(ca_key), 0o600)
        _write(ca_cert_path, ca_cert.public_bytes(serialization.Encoding.PEM), 0o644)
    else:
        loaded = serialization.load_pem_private_key(ca_key_path.read_bytes(), password=None)
        if not isinstance(loaded, ec.EllipticCurvePrivateKey):
            raise CertError(f"{ca_key_path}: not a key this command made")
        ca_key = loaded
        ca_cert = x509.load_pem_x509_certificate(ca_cert_path.read_bytes())
    ca_pem = ca_cert.public_bytes(serialization.Encoding.PEM)
    made = []
    for host in hosts:
        key = ec.generate_private_key(ec.SECP256R1())
        alt: list[x509.GeneralName] = [x509.DNSName(host), x509.DNSName("localhost")]
        alt.append(x509.IPAddress(ipaddress.ip_address("127.0.0.1")))
        for san in sans:
            try:
                alt.append(x509.IPAddress(ipaddress.ip_address(san)))
            except ValueError:
                alt.append(x509.DNSName(san))
        cert = (
            x509.CertificateBuilder()
            .subject_name(x509.Name([x509.NameAttribute(NameOID.COMMON_NAME, host)]))
            .issuer_name(ca_cert.subject)
            .public_key(key.public_key())
            .serial_number(x509.random_serial_number())
            .not_valid_before(start)
            .not_valid_after(min(now + datetime.timedelta(days=days), ca_cert.not_valid_after_utc))
            .add_extension(x509.BasicConstraints(ca=False, path_length=None), critical=True)
            .add_extension(x509.SubjectAlternativeName(alt), critical=False)
            .add_extension(x509.ExtendedKeyUsage(BOTH_WAYS), critical=False)
            .sign(ca_key, hashes.SHA256())
        )
        out = root / host
        out.mkdir(mode=0o700)
        _write(out / KEY_FILE, _pkcs8(key), 0o600)
        _write(out / CERT_FILE, cert.public_bytes(serialization.Encoding.PEM), 0o644)
        _write(out / CA_FILE, ca_pem, 0o644)
        made.append(out)
    return Issued(ca_created, tuple(made))


def _pkcs8(key: ec.EllipticCurvePrivateKey) -> bytes:
    """An unencrypted PKCS#8 PEM key (what rustls reads)."""
    return key.private_bytes(
        serialization.Encoding.PEM,
        serialization.PrivateFormat.PKCS8,
        serialization.NoEncryption(),
    )


__all__ = ["CA_KEY_FILE", "CertError", "Issued", "check_names", "make_certs"]
