"""The live AUV's persisted Raft state: the file, and the host's persist-before-send rule."""

from __future__ import annotations

import stat

import msgpack
import pytest

from agents.auv import AuvAgent, Outbound
from agents.consensus import HardState, Heartbeat, VoteRequest
from agents.messages import Command
from agents.task import TaskState
from swarm.live.raft_store import RaftStore, StateFileError, clear_state_files, state_file_path
from swarm.mission.hosts import AuvHost
from swarm.mission.paths import CONFIGS
from swarm.mission.scenario import load_scenario
from swarm.mission.wiring import agent_params
from swarm.net.bus import Keys
from swarm.net.codec import SCHEMA_VERSION, Codec

STATE = HardState(term=7, voted_for=3, task_term=6, task_version=4, task=TaskState(reason="kept"))


def store(tmp_path, swarm: str = "s1", node: int = 2, fsync: bool = True) -> RaftStore:
    return RaftStore(state_file_path(tmp_path, node), swarm, node, fsync=fsync)


def test_saved_state_loads_back_and_the_file_is_private(tmp_path):
    s = store(tmp_path)
    assert s.load() is None  # no file yet: a first start
    s.save(STATE)
    s.save(STATE)  # replacing works
    assert s.load() == STATE
    assert stat.S_IMODE(s.path.stat().st_mode) == 0o600
    assert [p.name for p in tmp_path.iterdir()] == ["auv2.raft"]  # no temporary left
    assert s.saves == 2 and s.save_seconds > 0.0


@pytest.mark.parametrize(
    ("content", "why"),
    [
        (b"", "unreadable|malformed"),
        (b"\x93garbage", "malformed"),
        (msgpack.packb([SCHEMA_VERSION, "raft.hard_state", "s1", 2, 0, ["x"]]), "invalid"),
    ],
    ids=["empty", "garbage", "wrong fields"],
)
def test_unusable_file_is_an_error_that_names_it(tmp_path, content: bytes, why: str):
    s = store(tmp_path)
    s.path.write_bytes(content)
    with pytest.raises(StateFileError, match=why) as e:
        s.load()
    assert str(s.path) in str(e.value)


def test_file_of_another_swarm_or_auv_is_refused(tmp_path):
    store(tmp_path, swarm="other").save(STATE)
    with pytest.raises(StateFileError, match="foreign"):
        store(tmp_path).load()
    store(tmp_path, node=3).save(STATE)
    s = store(tmp_path, node=2)
    s.path.write_bytes(state_file_path(tmp_path, 3).read_bytes())
    with pytest.raises(StateFileError, match="AUV3"):
        s.load()


def test_a_new_launch_clears_every_state_file(tmp_path):
    for n in (1, 2):
        store(tmp_path, node=n).save(STATE)
    (tmp_path / "world.log").write_text("kept")
    clear_state_files(tmp_path)
    assert [p.name for p in tmp_path.iterdir()] == ["world.log"]


# --- the host ------------------------------------------------------------------------
class RecordingBus:
    node_id = 2

    def __init__(self, log: list) -> None:
        self.log = log

    def publish(self, key: str, payload: bytes) -> None:
        self.log.append(("publish", key))

    def subscribe(self, key_expr: str, handler) -> None:
        pass


def host(log: list, persist) -> AuvHost:
    loaded = load_scenario(CONFIGS / "table1.toml")
    agent = AuvAgent(agent_params(loaded.config, 2, "proposed", 1, False), loaded.chart)
    return AuvHost(agent, RecordingBus(log), Codec("s1"), Keys("s1"), lambda: 50.0, persist)


def test_host_persists_a_vote_before_sending_it():
    log: list = []
    h = host(log, lambda hs: log.append(("persist", hs.term, hs.voted_for)))
    h.agent.on_timer(0.0)  # arms the consensus timers
    h.send(h.agent.on_message(3, VoteRequest(1, 3, 0, 0), 50.0))
    assert log == [("persist", 1, 3), ("publish", "auv/s1/raft/3/2")]
    h.send([])  # nothing changed: nothing written
    assert len(log) == 2


def test_host_that_cannot_persist_sends_no_consensus_message():
    log: list = []

    def broken(hs: HardState) -> None:
        raise OSError(28, "No space left on device")

    h = host(log, broken)
    h.agent.on_timer(0.0)
    out = h.agent.on_message(3, VoteRequest(1, 3, 0, 0), 50.0)
    h.send([*out, Outbound("cmd", Command(1, 1.0, 0.0))])
    assert log == [("publish", "auv/s1/auv/2/cmd")]  # the vote stays unsent
    assert h.dropped["persist_error"] == 1


def test_message_that_cannot_be_encoded_is_counted_and_the_rest_still_go():
    log: list = []
    h = host(log, None)
    huge = Heartbeat(2**60, 2, 2, 2**60, 1, None)
    h.send([Outbound("raft", huge), Outbound("cmd", Command(1, 1.0, 0.0))])
    assert log == [("publish", "auv/s1/auv/2/cmd")]
    assert h.dropped["encode_error"] == 1
