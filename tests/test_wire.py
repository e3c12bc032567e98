"""The acoustic frame layout: round trips at the stated resolutions, the tag, the errors.

Each property compares a decoded frame with the frame it was made from, field by
field, against the resolution the module docstring promises; the exact cases pin
the sizes, the tag and the replay guard.
"""

from __future__ import annotations

import dataclasses
import hashlib
import hmac
import math

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from agents.comms import plan_codec
from agents.comms.wire import (
    HEADER_BYTES,
    STATE_BYTES,
    TAG_BYTES,
    TARGET_BYTES,
    AckItem,
    AcousticFrame,
    FrameError,
    HeartbeatItem,
    ObstacleItem,
    PlanChunkItem,
    PreVoteRequestItem,
    PreVoteResponseItem,
    ReplayGuard,
    StateField,
    TargetField,
    VoteRequestItem,
    VoteResponseItem,
    decode_frame,
    encode_frame,
    frame_bytes,
    item_bytes,
    quantize,
)

KEY = b"swarm-key-0123456789"
TAU = 2.0 * math.pi
EPS = 1e-9

u16 = st.integers(0, 0xFFFF)
ids = st.integers(0, 254)
coords = st.floats(0.0, 6553.5)
STATE = StateField(1200.0, 800.0, 1.0, 1.5, 7, 2, "follower")
TARGET = TargetField(99.0, 1300.0, 850.0, 0.5, -0.25)


def frame(**changes: object) -> AcousticFrame:
    base = AcousticFrame(3, 100.0, STATE, TARGET, (VoteResponseItem(2, True),))
    return dataclasses.replace(base, **changes)


def with_tag(body: bytes, key: bytes = KEY) -> bytes:
    """A body with a valid tag: reaches the checks that come after the tag's."""
    return body + hmac.new(key, b"auv-frame-1" + body, hashlib.sha256).digest()[:4]


def angle_error(a: float, b: float) -> float:
    return abs((a - b + math.pi) % TAU - math.pi)


# -- strategies -------------------------------------------------------------------------


@st.composite
def frames(draw: st.DrawFn) -> AcousticFrame:
    stamp = draw(st.floats(0.0, 167772.15))
    state = StateField(
        draw(coords),
        draw(coords),
        draw(st.floats(-20.0, 20.0)),
        draw(st.floats(0.0, 6.0)),
        draw(u16),
        draw(st.one_of(st.just(-1), ids)),
        draw(st.sampled_from(("follower", "candidate", "leader"))),
    )
    target = None
    if draw(st.booleans()):
        target = TargetField(
            draw(st.floats(stamp - 40.0, stamp + 5.0)),
            draw(coords),
            draw(coords),
            draw(st.floats(-8.0, 8.0)),
            draw(st.floats(-8.0, 8.0)),
        )
    sent_at = st.floats(max(0.0, stamp - 655.0), stamp + 2.0)
    simple = st.one_of(
        st.builds(AckItem, ids, st.booleans(), u16, sent_at),
        st.builds(PreVoteRequestItem, u16, u16),
        st.builds(PreVoteResponseItem, ids, st.booleans(), u16),
        st.builds(VoteRequestItem, u16, u16),
        st.builds(VoteResponseItem, ids, st.booleans()),
        st.builds(
            ObstacleItem,
            st.floats(stamp - 40.0, stamp + 5.0),
            coords,
            coords,
            st.floats(-8.0, 8.0),
            st.floats(-8.0, 8.0),
            st.floats(0.0, 30.0),
        ),
    )
    items: list = draw(st.lists(simple, max_size=6))
    if draw(st.booleans()):
        blob = draw(st.binary(max_size=600))
        n = plan_codec.n_chunks(len(blob))
        heartbeat = HeartbeatItem(draw(u16), len(blob), draw(u16), plan_codec.plan_digest(blob))
        chunks = []
        if n:
            for i in draw(st.lists(st.integers(0, n - 1), max_size=4)):
                start, end = plan_codec.chunk_bounds(len(blob), i)
                chunks.append(PlanChunkItem(i, blob[start:end]))
        at = draw(st.integers(0, len(items)))
        items[at:at] = [heartbeat, *chunks]
    return AcousticFrame(draw(ids), stamp, state, target, tuple(items))


# -- round trips ------------------------------------------------------------------------


@settings(deadline=None, max_examples=300)
@given(frames(), st.binary(min_size=1, max_size=32))
def test_decode_of_encode_is_quantize_and_quantize_is_idempotent(
    f: AcousticFrame, key: bytes
) -> None:
    data = encode_frame(f, key)
    assert len(data) == frame_bytes(f)
    q = decode_frame(data, key)
    assert q == quantize(f)
    assert quantize(q) == q
    assert encode_frame(q, key) == data


@settings(deadline=None, max_examples=300)
@given(frames())
def test_each_field_is_within_its_resolution(f: AcousticFrame) -> None:
    q = quantize(f)
    assert (q.sender, q.state.term, q.state.leader, q.state.role) == (
        f.sender,
        f.state.term,
        f.state.leader,
        f.state.role,
    )
    assert 0.0 <= f.stamp - q.stamp < 0.01  # floored: never later than the true time
    assert abs(q.state.x - f.state.x) <= 0.05 + EPS
    assert abs(q.state.y - f.state.y) <= 0.05 + EPS
    assert 0.0 <= q.state.phi < TAU
    assert angle_error(q.state.phi, f.state.phi) <= math.pi / 65536 + EPS
    assert abs(q.state.v - min(f.state.v, 5.1)) <= 0.01 + EPS
    if f.target is None:
        assert q.target is None
    else:
        assert q.target is not None
        assert abs(q.target.x - f.target.x) <= 0.05 + EPS
        assert abs(q.target.y - f.target.y) <= 0.05 + EPS
        for got, true in ((q.target.vx, f.target.vx), (q.target.vy, f.target.vy)):
            assert abs(got - min(max(true, -6.35), 6.35)) <= 0.025 + EPS
        age = min(max(q.stamp - f.target.t, 0.0), 25.5)
        assert abs((q.stamp - q.target.t) - age) <= 0.05 + EPS
    assert len(q.items) == len(f.items)
    for got, true in zip(q.items, f.items, strict=True):
        if isinstance(true, AckItem):
            assert (got.to, got.ok, got.task_version) == (true.to, true.ok, true.task_version)
            echo = min(true.sent_at, q.stamp)
            assert 0.0 <= echo - got.sent_at < 0.01  # floored too: the lease only shortens
        elif isinstance(true, ObstacleItem):
            assert abs(got.x - true.x) <= 0.05 + EPS and abs(got.y - true.y) <= 0.05 + EPS
            for g, t in ((got.vx, true.vx), (got.vy, true.vy)):
                assert abs(g - min(max(t, -6.35), 6.35)) <= 0.025 + EPS
            # rounded up, so the keep-out never shrinks (clamped at 25.5 m)
            assert min(true.radius, 25.5) - EPS <= got.radius < min(true.radius, 25.5) + 0.1
            age = min(max(q.stamp - true.t, 0.0), 25.5)
            assert abs((q.stamp - got.t) - age) <= 0.05 + EPS
        else:
            assert got == true


def test_item_and_frame_sizes_are_the_stated_ones() -> None:
    assert (HEADER_BYTES, STATE_BYTES, TARGET_BYTES, TAG_BYTES) == (5, 10, 7, 4)
    sizes = {
        HeartbeatItem(1, 40, 3, 9): 9,
        AckItem(1, True, 2, 3.0): 6,
        PreVoteRequestItem(1, 2): 5,
        PreVoteResponseItem(1, True, 3): 4,
        VoteRequestItem(1, 2): 5,
        VoteResponseItem(1, False): 2,
        PlanChunkItem(0, b"12345678"): 9,
        ObstacleItem(4.0, 100.0, 120.0, 5.6, -1.0, 3.0): 9,
    }
    for item, size in sizes.items():
        assert item_bytes(item) == size, item
    bare = AcousticFrame(1, 5.0, STATE, None, ())
    assert len(encode_frame(bare, KEY)) == frame_bytes(bare) == 19
    full = AcousticFrame(1, 5.0, STATE, TARGET, tuple(sizes))
    assert len(encode_frame(full, KEY)) == frame_bytes(full) == 19 + 7 + sum(sizes.values())


def test_a_chunk_takes_its_length_from_the_heartbeat_of_its_frame() -> None:
    blob = bytes(range(50))  # 50 B: 7 chunks of 8 B and a last one of 2 B
    hb = HeartbeatItem(4, len(blob), 0b1000000, plan_codec.plan_digest(blob))
    f = frame(items=(hb, PlanChunkItem(6, blob[48:]), PlanChunkItem(0, blob[:8])))
    q = decode_frame(encode_frame(f, KEY), KEY)
    assert q.items == f.items


def test_a_stamp_is_floored_never_rounded_up() -> None:
    for stamp in (0.29, 0.07, 1.005, 100.019999, 167772.15):
        q = quantize(frame(stamp=stamp))
        assert q.stamp <= stamp
        assert stamp - q.stamp < 0.01
    assert quantize(frame(stamp=100.019999)).stamp == 100.01


def test_an_acks_sent_at_unwraps_to_the_latest_time_at_or_before_the_stamp() -> None:
    def echo(stamp: float, sent_at: float) -> float:
        (ack,) = quantize(frame(stamp=stamp, items=(AckItem(1, True, 0, sent_at),))).items
        return ack.sent_at

    assert echo(1000.0, 999.5) == 999.5
    assert echo(2000.0, 134465 / 100) == 134465 / 100  # the oldest echo that unwraps
    assert echo(700.0, 50.0) == 50.0  # ticks past one wrap
    assert echo(1000.0, 1000.5) == 1000.0  # the leader's clock ahead: sent as the stamp
    with pytest.raises(ValueError, match="^sent_at:"):
        echo(2000.0, 134464 / 100)


def test_leader_none_is_255_on_the_wire() -> None:
    data = encode_frame(frame(state=dataclasses.replace(STATE, leader=-1)), KEY)
    assert data[HEADER_BYTES + 9] == 255
    assert decode_frame(data, KEY).state.leader == -1


# -- the tag ----------------------------------------------------------------------------


def test_a_flipped_bit_anywhere_fails_the_tag() -> None:
    blob = bytes(range(30))
    hb = HeartbeatItem(4, len(blob), 1, plan_codec.plan_digest(blob))
    data = encode_frame(
        frame(items=(hb, PlanChunkItem(0, blob[:8]), AckItem(1, True, 3, 99.0))), KEY
    )
    for i in range(len(data)):
        for bit in range(8):
            bad = bytearray(data)
            bad[i] ^= 1 << bit
            with pytest.raises(FrameError) as err:
                decode_frame(bytes(bad), KEY)
            assert err.value.reason == "bad_tag", (i, bit)


def test_a_wrong_key_fails_the_tag() -> None:
    data = encode_frame(frame(), KEY)
    with pytest.raises(FrameError) as err:
        decode_frame(data, b"another key")
    assert err.value.reason == "bad_tag"


def test_a_truncated_or_extended_frame_is_short_or_fails_the_tag() -> None:
    data = encode_frame(frame(), KEY)
    for n in range(len(data)):
        with pytest.raises(FrameError) as err:
            decode_frame(data[:n], KEY)
        assert err.value.reason == ("short" if n < 19 else "bad_tag"), n
    with pytest.raises(FrameError) as err:
        decode_frame(data + b"\x00", KEY)
    assert err.value.reason == "bad_tag"


def test_a_frame_error_is_a_value_error_with_its_reason() -> None:
    err = FrameError("layout", "item type 9")
    assert isinstance(err, ValueError)
    assert err.reason == "layout"
    assert "item type 9" in str(err)


# -- layout errors behind a valid tag ---------------------------------------------------


def body_of(f: AcousticFrame) -> bytearray:
    return bytearray(encode_frame(f, KEY)[:-TAG_BYTES])


def reason_of(data: bytes) -> str:
    with pytest.raises(FrameError) as err:
        decode_frame(data, KEY)
    return err.value.reason


def test_another_layout_version_is_refused_after_the_tag() -> None:
    body = body_of(frame())
    body[0] = (body[0] & 0x3F) | 2 << 6
    assert reason_of(with_tag(bytes(body))) == "version"
    assert reason_of(with_tag(bytes(body), b"other")) == "bad_tag"  # the tag is checked first


def test_malformed_bodies_are_layout_errors() -> None:
    plain = body_of(frame(items=()))
    role3 = bytearray(plain)
    role3[0] |= 0b11 << 4
    reserved = bytearray(plain)
    reserved[0] |= 1
    sender255 = bytearray(plain)
    sender255[1] = 255
    cases = {
        "role 3": role3,
        "reserved bit": reserved,
        "sender 255": sender255,
        "unknown item type": plain + bytes((0x90,)),
        "cut item": plain + bytes((0x20, 1, 0)),
        "chunk without heartbeat": plain + bytes((0x70,)) + bytes(8),
        "chunk past the plan": body_of(frame(items=(HeartbeatItem(1, 8, 1, 0),)))
        + bytes((0x71,))
        + bytes(8),
        "two heartbeats": plain + bytes((0x10,)) + bytes(8) + bytes((0x10,)) + bytes(8),
        "flag on a vote request": plain + bytes((0x51, 0, 1, 0, 1)),
        "ack to 255": plain + bytes((0x21, 255, 0, 1, 0, 0)),
        "target cut short": bytearray((plain[0] | 0b1000,)) + plain[1:] + bytes(3),
    }
    for name, body in cases.items():
        assert reason_of(with_tag(bytes(body))) == "layout", name


# -- values out of range ----------------------------------------------------------------


@pytest.mark.parametrize(
    ("field", "bad"),
    [
        ("sender", frame(sender=255)),
        ("sender", frame(sender=-1)),
        ("stamp", frame(stamp=-0.01)),
        ("stamp", frame(stamp=167772.16)),
        ("stamp", frame(stamp=math.nan)),
        ("x", frame(state=dataclasses.replace(STATE, x=-0.1))),
        ("y", frame(state=dataclasses.replace(STATE, y=6553.6))),
        ("phi", frame(state=dataclasses.replace(STATE, phi=math.inf))),
        ("v", frame(state=dataclasses.replace(STATE, v=-0.5))),
        ("term", frame(state=dataclasses.replace(STATE, term=65536))),
        ("term", frame(state=dataclasses.replace(STATE, term=-1))),
        ("leader", frame(state=dataclasses.replace(STATE, leader=255))),
        ("leader", frame(state=dataclasses.replace(STATE, leader=-2))),
        ("role", frame(state=dataclasses.replace(STATE, role="boss"))),
        ("target.x", frame(target=dataclasses.replace(TARGET, x=7000.0))),
        ("target.t", frame(target=dataclasses.replace(TARGET, t=math.nan))),
        ("task_version", frame(items=(AckItem(1, True, 70000, 99.0),))),
        ("to", frame(items=(VoteResponseItem(255, True),))),
        ("ok", frame(items=(AckItem(1, 1, 2, 99.0),))),
        ("task_term", frame(items=(VoteRequestItem(-1, 0),))),
        ("prevote_term", frame(items=(PreVoteResponseItem(1, True, 65536),))),
        ("plan_changed", frame(items=(HeartbeatItem(1, 10, 1 << 16, 0),))),
        ("items", frame(items=(PlanChunkItem(0, b"12345678"),))),
        ("items", frame(items=(HeartbeatItem(1, 0, 0, 0), HeartbeatItem(2, 0, 0, 0)))),
        ("items", frame(items=("not an item",))),
        ("data", frame(items=(HeartbeatItem(1, 10, 1, 0), PlanChunkItem(0, b"1234567")))),
        ("index", frame(items=(HeartbeatItem(1, 10, 1, 0), PlanChunkItem(2, b"12")))),
    ],
)
def test_a_value_out_of_range_raises_naming_its_field(field: str, bad: AcousticFrame) -> None:
    with pytest.raises(ValueError, match=f"^{field}:"):
        encode_frame(bad, KEY)


def test_values_that_can_be_clamped_are() -> None:
    q = quantize(
        frame(
            state=dataclasses.replace(STATE, v=9.0, phi=-0.5),
            target=TargetField(10.0, 1300.0, 850.0, 20.0, -20.0),  # 90 s old
        )
    )
    assert q.state.v == 5.1
    assert q.state.phi == pytest.approx(TAU - 0.5, abs=1e-4)
    assert (q.target.vx, q.target.vy) == (6.35, -6.35)
    assert q.target.t == pytest.approx(100.0 - 25.5)
    future = quantize(frame(target=dataclasses.replace(TARGET, t=101.0)))
    assert future.target.t == 100.0  # age 0: a contact is never dated after the stamp


# -- replays ----------------------------------------------------------------------------


def test_replay_guard_accepts_rising_stamps_and_refuses_a_replay() -> None:
    guard = ReplayGuard(max_age_s=10.0)
    assert guard.check(1, 100.0, now=100.5) is None
    assert guard.check(1, 100.0, now=100.6) == "replayed"
    assert guard.check(1, 99.0, now=100.6) == "replayed"
    assert guard.check(2, 99.0, now=100.6) is None  # senders are apart
    assert guard.check(1, 104.0, now=104.2) is None


def test_replay_guard_refuses_stale_and_future_frames_and_remembers_neither() -> None:
    guard = ReplayGuard(max_age_s=10.0, max_skew_s=1.0)
    assert guard.check(1, 89.9, now=100.0) == "stale"
    assert guard.check(1, 90.0, now=100.0) is None  # exactly max_age old: still fresh
    assert guard.check(1, 101.5, now=100.0) == "future"
    assert guard.check(1, 101.0, now=100.0) is None  # exactly max_skew ahead: fresh
    assert guard.check(1, 100.5, now=100.2) == "replayed"
    # a refused future frame is not remembered: the genuine one below it still passes
    assert guard.check(2, 150.0, now=100.0) == "future"
    assert guard.check(2, 100.0, now=100.0) is None


def test_a_restarted_receiver_refuses_old_recordings_and_each_recent_one_once() -> None:
    recorded = [90.0 + i for i in range(11)]  # one frame a second of sender 1
    before = ReplayGuard(max_age_s=5.0)
    for stamp in recorded:
        assert before.check(1, stamp, now=stamp + 0.2) is None
    after = ReplayGuard(max_age_s=5.0)  # the receiver restarted at t = 101 and forgot
    now = 101.0
    assert [after.check(1, s, now) for s in recorded[:5]] == ["stale"] * 5
    assert after.check(1, 98.0, now) is None  # inside the window: once
    assert after.check(1, 98.0, now) == "replayed"
    assert after.check(1, 97.0, now) == "replayed"
    assert after.check(1, 101.0, now + 0.2) is None  # the sender's next genuine frame
    assert after.check(1, 100.0, now + 0.2) == "replayed"


def test_replay_guard_bounds_must_make_sense() -> None:
    with pytest.raises(ValueError):
        ReplayGuard(max_age_s=0.0)
    with pytest.raises(ValueError):
        ReplayGuard(max_age_s=1.0, max_skew_s=-1.0)
