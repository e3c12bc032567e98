"""`swarm tls` certificates and the checks a node makes of its TLS directory and endpoints."""

from __future__ import annotations

import os
import stat
import subprocess
import sys
from pathlib import Path

import pytest
from cryptography import x509

from swarm.live.options import AuvOptions
from swarm.net.tls import TlsError, TlsFiles, check_endpoints
from swarm.net.zenohbus import SessionError, open_session
from swarm.ops.certs import CA_KEY_FILE, CertError, make_certs
from swarm.ops.launcher import free_ports

ROOT = Path(__file__).resolve().parents[1]


def mode(p: Path) -> int:
    return stat.S_IMODE(p.stat().st_mode)


def test_a_ca_and_one_directory_per_host_with_private_keys(tmp_path: Path) -> None:
    out = tmp_path / "certs"
    issued = make_certs(out, ["router", "auv1"], days=30, extra_sans=["10.0.0.7", "sub.example"])
    assert issued.ca_created and [p.name for p in issued.hosts] == ["router", "auv1"]
    assert mode(out) == 0o700 and mode(out / CA_KEY_FILE) == 0o600
    ca = x509.load_pem_x509_certificate((out / "ca.pem").read_bytes())
    for host in ("router", "auv1"):
        files = TlsFiles.from_dir(out / host)
        assert mode(out / host) == 0o700 and mode(files.key) == 0o600
        assert files.ca.read_bytes() == (out / "ca.pem").read_bytes()
        cert = x509.load_pem_x509_certificate(files.cert.read_bytes())
        cert.verify_directly_issued_by(ca)  # raises if the CA did not sign it
        sans = cert.extensions.get_extension_for_class(x509.SubjectAlternativeName).value
        assert host in sans.get_values_for_type(x509.DNSName)
        assert "sub.example" in sans.get_values_for_type(x509.DNSName)
        assert {str(ip) for ip in sans.get_values_for_type(x509.IPAddress)} >= {"10.0.0.7"}
        assert not cert.extensions.get_extension_for_class(x509.BasicConstraints).value.ca
        assert (cert.not_valid_after_utc - cert.not_valid_before_utc).days in (30, 29)


def test_a_second_run_reuses_the_ca_and_never_replaces_a_host(tmp_path: Path) -> None:
    out = tmp_path / "certs"
    make_certs(out, ["router"])
    ca_before = (out / "ca.pem").read_bytes()
    key_before = (out / "router" / "key.pem").read_bytes()
    issued = make_certs(out, ["auv2"])
    assert not issued.ca_created and (out / "ca.pem").read_bytes() == ca_before
    ca = x509.load_pem_x509_certificate(ca_before)
    x509.load_pem_x509_certificate(
        (out / "auv2" / "cert.pem").read_bytes()
    ).verify_directly_issued_by(ca)
    with pytest.raises(CertError, match="already exists"):
        make_certs(out, ["router"])
    assert (out / "router" / "key.pem").read_bytes() == key_before


@pytest.mark.parametrize(
    ("names", "match"),
    [([], "at least one"), (["a b"], "not a host name"), (["x", "x"], "twice"), (["-x"], "host")],
)
def test_bad_names_write_nothing(tmp_path: Path, names: list[str], match: str) -> None:
    with pytest.raises(CertError, match=match):
        make_certs(tmp_path / "certs", names)
    assert not (tmp_path / "certs").exists()


def test_a_tls_directory_must_be_complete_and_its_key_private(tmp_path: Path) -> None:
    make_certs(tmp_path / "c", ["n"])
    host = tmp_path / "c" / "n"
    with pytest.raises(TlsError, match="not a directory"):
        TlsFiles.from_dir(tmp_path / "nowhere")
    os.chmod(host / "key.pem", 0o644)
    with pytest.raises(TlsError, match="chmod 600"):
        TlsFiles.from_dir(host)
    os.chmod(host / "key.pem", 0o600)
    (host / "cert.pem").unlink()
    with pytest.raises(TlsError, match="missing cert.pem"):
        TlsFiles.from_dir(host)


def test_zenoh_settings_ask_for_mutual_tls() -> None:
    s = TlsFiles(Path("/c/ca.pem"), Path("/c/cert.pem"), Path("/c/key.pem")).zenoh_settings()
    assert s["enable_mtls"] is True and s["root_ca_certificate"] == "/c/ca.pem"
    assert s["listen_certificate"] == s["connect_certificate"] == "/c/cert.pem"
    assert s["listen_private_key"] == s["connect_private_key"] == "/c/key.pem"


def test_endpoints_must_match_the_tls_setting() -> None:
    check_endpoints(["tls/127.0.0.1:7447"], tls=True)
    check_endpoints(["tcp/127.0.0.1:7447"], tls=False)
    with pytest.raises(TlsError, match="must be tls/"):
        check_endpoints(["tls/a:1", "tcp/b:2"], tls=True)
    with pytest.raises(TlsError, match="needs --tls"):
        check_endpoints(["tls/a:1"], tls=False)
    with pytest.raises(ValueError, match="must be tls/"):
        AuvOptions(scenario="s.toml", swarm="x", id=1, tls="/d", connect=("tcp/a:1",))


def swarm(*argv: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [sys.executable, "-m", "swarm.cli", *argv],
        capture_output=True,
        text=True,
        timeout=60,
        cwd=ROOT,
        env={**os.environ, "PYTHONPATH": str(ROOT)},
    )


def test_cli_makes_certificates_and_refuses_bad_input_in_one_line(tmp_path: Path) -> None:
    out = tmp_path / "certs"
    r = swarm("tls", str(out), "--names", "router,world")
    assert r.returncode == 0, r.stderr
    assert "created the swarm's CA" in r.stdout and "--tls" in r.stdout
    r = swarm("tls", str(out), "--names", "world")
    assert r.returncode == 2 and r.stderr.count("\n") == 1 and "already exists" in r.stderr
    r = swarm("router", "--tls", str(tmp_path / "nowhere"))
    assert r.returncode == 2 and "not a directory" in r.stderr
    r = swarm("router", "--tls", str(out / "router"), "--listen", "tcp/127.0.0.1:1")
    assert r.returncode == 2 and "must be tls/" in r.stderr


def test_a_session_that_reaches_nothing_is_one_line_naming_the_endpoint(tmp_path: Path) -> None:
    (port,) = free_ports(1)  # nothing listens there
    with pytest.raises(SessionError, match=f"tcp/127.0.0.1:{port}") as e:
        open_session([], [f"tcp/127.0.0.1:{port}"], mode="client")
    assert "\n" not in str(e.value) and ".rs:" not in str(e.value)
    make_certs(tmp_path / "c", ["auv1"])
    r = swarm(
        "node", "auv", str(ROOT / "configs" / "table1.toml"), "--id", "1", "--swarm", "t",
        "--raft-state", "off", "--tls", str(tmp_path / "c" / "auv1"),
        "--connect", f"tls/127.0.0.1:{port}",
    )  # fmt: skip
    assert r.returncode == 2 and "same swarm CA" in r.stderr
    assert "Traceback" not in r.stderr and r.stderr.strip().splitlines()[-1].startswith("swarm:")
