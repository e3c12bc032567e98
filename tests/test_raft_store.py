"""The live AUV's persisted Raft state: the file, and the host's persist-before-send rule."""

from __future__ import annotations

import dataclasses
import stat
import struct
import zlib

import msgpack
import pytest

from agents.auv import AuvAgent, Outbound
from agents.consensus import HardState, Heartbeat, PreVoteResponse, VoteRequest, VoteResponse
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


def _slot(seq: int, payload: bytes, crc_delta: int = 0) -> bytes:
    crc = zlib.crc32(payload, zlib.crc32(struct.pack("<QI", seq, len(payload)))) + crc_delta
    return struct.pack("<QII", seq, len(payload), crc & 0xFFFFFFFF) + payload


def _file(*slots: bytes, slot_size: int = 4096) -> bytes:
    out = bytearray(4096 + 2 * slot_size)
    out[:12] = struct.pack("<8sI", b"SWRAFT2\0", slot_size)
    for i, body in enumerate(slots):
        out[4096 + i * slot_size : 4096 + i * slot_size + len(body)] = body
    return bytes(out)


WRONG_FIELDS = msgpack.packb([SCHEMA_VERSION, "raft.hard_state", "s1", 2, 0, ["x"]])


@pytest.mark.parametrize(
    ("content", "why"),
    [
        (b"", "not a state file"),
        (b"\x93garbage", "not a state file"),
        (_file(_slot(1, WRONG_FIELDS)), "invalid"),
        (_file(_slot(1, b"\x93garbage", crc_delta=1)), "torn slot"),
        (_file(), "no intact slot"),
    ],
    ids=["empty", "garbage", "wrong fields", "torn", "no slot"],
)
def test_unusable_file_is_an_error_that_names_it(tmp_path, content: bytes, why: str):
    s = store(tmp_path)
    s.path.write_bytes(content)
    with pytest.raises(StateFileError, match=why) as e:
        s.load()
    assert str(s.path) in str(e.value)


def test_saves_alternate_slots_and_a_torn_newest_slot_leaves_the_one_before(tmp_path):
    s = store(tmp_path)
    states = [dataclasses.replace(STATE, term=STATE.term + k) for k in range(3)]
    for st in states:
        s.save(st)
    size = s.path.stat().st_size
    assert store(tmp_path).load() == states[-1]
    # The third save went to slot 0 (saves 1, 3 in slot 0; 2 in slot 1). Tear it.
    raw = bytearray(s.path.read_bytes())
    raw[4096 + 20] ^= 0xFF
    s.path.write_bytes(bytes(raw))
    assert store(tmp_path).load() == states[1]
    assert s.path.stat().st_size == size  # saves in place never grow the file


def test_a_reloaded_store_goes_on_in_place_and_grows_when_a_state_outgrows_its_slot(tmp_path):
    s = store(tmp_path)
    s.save(STATE)
    s.close()
    again = store(tmp_path)
    assert again.load() == STATE
    inode = again.path.stat().st_ino
    newer = dataclasses.replace(STATE, term=9)
    again.save(newer)
    assert again.path.stat().st_ino == inode  # written in place, not replaced
    assert store(tmp_path).load() == newer
    long_track = tuple((k * 1.5, 1.25, 2.75) for k in range(400))
    big = dataclasses.replace(STATE, term=10, task=TaskState(track=long_track))
    again.save(big)
    assert store(tmp_path).load() == big and again.path.stat().st_ino != inode  # grown
    again.save(newer)
    assert store(tmp_path).load() == newer
    assert [p.name for p in tmp_path.iterdir()] == ["auv2.raft"]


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


def candidate_outs(h: AuvHost) -> list:
    """Drive the host's node through a won poll; the call that makes it a candidate."""
    h.agent.on_timer(0.0)
    t = 10.0  # past any election timeout
    h.send(h.agent.on_timer(t))
    assert h.agent.raft.pre_candidate
    term = h.agent.raft.term
    h.send(h.agent.on_message(3, PreVoteResponse(term, 3, True, term + 1), t))
    return h.agent.on_message(4, PreVoteResponse(term, 4, True, term + 1), t)


def test_host_sends_vote_requests_before_the_write_and_answers_after_it():
    log: list = []
    h = host(log, lambda hs: log.append(("persist", hs.term, hs.voted_for)))
    outs = candidate_outs(h)
    assert h.agent.raft.role == "candidate"
    del log[:]
    h.send(outs)
    assert log == [("publish", "auv/s1/raft/all/2"), ("persist", 1, 2)]
    # An answer of a changed state waits for the write, whatever the order it came in.
    del log[:]
    ack = h.agent.on_message(3, Heartbeat(5, 3, 3, 5, 1, None), 11.0)
    h.send([*ack, Outbound("cmd", Command(1, 1.0, 0.0))])
    assert log == [
        ("publish", "auv/s1/auv/2/cmd"),
        ("persist", 5, None),
        ("publish", "auv/s1/raft/3/2"),
    ]


def test_candidate_whose_vote_is_not_on_disk_stands_down_and_cannot_win():
    log: list = []
    fail = {"on": False}

    def flaky(hs: HardState) -> None:
        if fail["on"]:
            raise OSError(5, "Input/output error")
        log.append(("persist", hs.term))

    h = host(log, flaky)
    outs = candidate_outs(h)
    fail["on"] = True
    h.send(outs)
    raft = h.agent.raft
    assert raft.role == "follower" and not raft.pre_candidate
    assert h.dropped["persist_error"] == 1
    for voter in (3, 4, 5):  # every vote for the unsaved candidacy comes back granted
        h.send(h.agent.on_message(voter, VoteResponse(raft.term, voter, True), 10.01))
    assert raft.role == "follower" and raft.leader_id is None
