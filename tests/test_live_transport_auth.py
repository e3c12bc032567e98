"""Multi-host layout: a `swarm router --zenoh-auth` opens transports only to the swarm.

The router runs as its own process, as in docker-compose. A session with the
credentials derived from the swarm's key talks through it; a session without
them, or with another swarm's key, gets no transport: as a client its open
fails, as a peer nothing it publishes arrives and nothing it subscribes to is
delivered.
"""

from __future__ import annotations

import os
import subprocess
import sys
import time

import pytest

from swarm.net.auth import generate_key, write_key
from swarm.net.transport_auth import transport_password
from swarm.net.zenohbus import SessionError, open_session
from swarm.ops.launcher import endpoint, free_ports
from tests.live_swarm import wait_for

pytestmark = pytest.mark.live


def test_router_with_transport_auth_serves_only_the_swarm(tmp_path):
    key, other = generate_key(), generate_key()
    key_file = tmp_path / "swarm.key"
    write_key(key_file, key)
    (port,) = free_ports(1)
    ep = endpoint(port)
    router = subprocess.Popen(
        [sys.executable, "-m", "swarm.cli", "router", "--zenoh-auth"]
        + ["--key-file", str(key_file), "--listen", ep],
        stderr=subprocess.PIPE,
        text=True,
    )
    sessions = []
    try:
        line = router.stderr.readline()
        assert "transport authentication on" in line, line
        got: list[bytes] = []
        member = open_session([], [ep], mode="client", transport_key=key)
        sessions.append(member)
        member.declare_subscriber("t/**", lambda s: got.append(bytes(s.payload.to_bytes())))
        writer = open_session([], [ep], mode="client", transport_key=key)
        sessions.append(writer)
        wait_for(lambda: writer.put("t/x", b"member") or b"member" in got, 10, step=0.2)
        for name, creds in ((b"outsider", None), (b"other-swarm", other)):
            with pytest.raises(SessionError, match="Unable to connect"):
                open_session([], [ep], mode="client", transport_key=creds)  # refused outright
            s = open_session([], [ep], mode="peer", transport_key=creds)  # opens, links nowhere
            sessions.append(s)
            heard: list[bytes] = []
            s.declare_subscriber("t/**", lambda smp, h=heard: h.append(smp.payload.to_bytes()))
            for _ in range(10):
                s.put("t/x", name)
                writer.put("t/x", b"member again")
                time.sleep(0.1)
            assert name not in got and b"member again" not in heard  # (it hears itself)
        assert b"member again" in got
    finally:
        for s in sessions:
            s.close()
        router.terminate()
        router.wait(timeout=10)


def test_password_is_derived_not_the_key():
    key = generate_key()
    pw = transport_password(key)
    assert pw == transport_password(key) and pw != transport_password(generate_key())
    assert key.hex() not in pw


def test_router_zenoh_auth_without_key_is_one_line_and_exit_2():
    env = {k: v for k, v in os.environ.items() if k != "SWARM_KEY"}
    r = subprocess.run(
        [sys.executable, "-m", "swarm.cli", "router", "--zenoh-auth", "--listen", endpoint(1)],
        capture_output=True,
        text=True,
        env=env,
        timeout=60,
    )
    assert r.returncode == 2
    assert r.stderr.strip().count("\n") == 0 and "--zenoh-auth needs the swarm's key" in r.stderr
