"""The launcher's status socket: what it serves is what `swarm status` reads, privately."""

from __future__ import annotations

import asyncio
import os
import stat
import threading

import pytest

from swarm.ops.status_socket import StatusServer, bind_private, read_status, socket_path


@pytest.fixture
def run_dir(tmp_path):
    d = tmp_path / "sw"
    d.mkdir(mode=0o700)
    return d


def test_round_trip_serves_the_latest_snapshot_and_cleans_up(run_dir):
    path = socket_path(run_dir)
    state = {"n": 0}
    got: list[object] = []

    def snapshot() -> dict[str, object]:
        state["n"] += 1
        return {"swarm": "s", "calls": state["n"], "nodes": {"1": {"alive": True}}}

    async def main() -> None:
        server = StatusServer(path, snapshot)
        await server.start()
        assert stat.S_IMODE(os.lstat(path).st_mode) == 0o600
        for _ in range(2):  # the blocking client runs off the loop that serves it
            got.append(await asyncio.to_thread(read_status, path))
        await server.close()

    asyncio.run(main())
    assert got == [
        {"swarm": "s", "calls": 1, "nodes": {"1": {"alive": True}}},
        {"swarm": "s", "calls": 2, "nodes": {"1": {"alive": True}}},
    ]
    assert not path.exists()
    assert read_status(path) is None  # nothing answers: the caller falls back


def test_a_stale_socket_is_replaced_and_a_dead_one_answers_nothing(run_dir):
    path = socket_path(run_dir)
    bind_private(path).close()  # a launcher that died without cleaning up
    assert read_status(path) is None
    bind_private(path).close()  # the next launch of that name binds anew
    assert stat.S_ISSOCK(os.lstat(path).st_mode)


def test_refuses_a_directory_others_can_enter_or_a_file_that_is_not_a_socket(tmp_path):
    open_dir = tmp_path / "open"
    open_dir.mkdir(mode=0o755)
    os.chmod(open_dir, 0o755)
    with pytest.raises(OSError, match="private"):
        bind_private(socket_path(open_dir))
    priv = tmp_path / "priv"
    priv.mkdir(mode=0o700)
    socket_path(priv).write_text("not a socket")
    with pytest.raises(OSError, match="not a socket"):
        bind_private(socket_path(priv))
    assert socket_path(priv).read_text() == "not a socket"


def test_a_server_that_never_answers_times_out(run_dir):
    path = socket_path(run_dir)
    sock = bind_private(path)  # listens, accepts nothing, writes nothing
    try:
        result: list[object] = []
        t = threading.Thread(target=lambda: result.append(read_status(path, timeout=0.2)))
        t.start()
        t.join(5)
        assert result == [None]
    finally:
        sock.close()
