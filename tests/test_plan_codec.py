"""The plan codec: the blob at its stated resolutions, the chunks, and their assembly.

Round trips compare each decoded field with the plan it came from; the chunk
tests follow one plan from the leader's `PlanSender` through lost and
reordered chunks to a follower's `PlanAssembler`, including the short path where
a follower holding the previous version needs only the changed tail.
"""

from __future__ import annotations

import dataclasses
import math

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from agents.comms.plan_codec import (
    MAX_CHUNKS,
    REASONS,
    PlanAssembler,
    PlanSender,
    canonical,
    chunk_bounds,
    chunk_size,
    decode_plan,
    encode_plan,
    n_chunks,
    plan_digest,
)
from agents.task import TaskState

TAU = 2.0 * math.pi
EPS = 1e-9
TAIL_BYTES_3 = 3 + 4 + 1 + 1 + 3 * 6  # the volatile tail with three track samples

coords = st.floats(0.0, 6553.5)
xy = st.tuples(coords, coords)


@st.composite
def tasks(draw: st.DrawFn, max_points: int = 50) -> TaskState:
    n = draw(st.integers(0, max_points))
    points = tuple(draw(st.lists(xy, min_size=n, max_size=n)))
    auvs = draw(st.lists(st.integers(0, 254), max_size=50, unique=True))
    slots = draw(st.permutations(range(n)))
    assignment = tuple(zip(auvs, slots, strict=False))
    t = draw(st.floats(0.0, 167000.0))
    times = sorted(draw(st.lists(st.floats(0.0, 600.0), max_size=20)))
    track = tuple((t + dt, draw(coords), draw(coords)) for dt in times)
    return TaskState(
        t=t,
        target_xy=draw(xy),
        target_heading=draw(st.floats(-10.0, 10.0)),
        base_point=draw(xy),
        radius=draw(st.floats(0.0, 6553.5)),
        points=points,
        assignment=assignment,
        track=track,
        live=tuple(draw(st.lists(st.integers(0, 254), max_size=50))),
        reason=draw(st.sampled_from((*REASONS, "chaos"))),
    )


def ring_task(n: int = 12, t: float = 40.0, shift: float = 0.0) -> TaskState:
    """A ring plan of n AUVs round (1000, 1000); `shift` moves only the volatile fields."""
    points = tuple(
        (1000.0 + 50.0 * math.cos(TAU * i / n), 1000.0 + 50.0 * math.sin(TAU * i / n))
        for i in range(n)
    )
    return TaskState(
        t=t,
        target_xy=(900.0 + shift, 950.0),
        target_heading=0.3,
        base_point=(1000.0, 1000.0),
        radius=50.0,
        points=points,
        assignment=tuple((i + 1, (i + 3) % n) for i in range(n)),
        track=tuple((t + k, 900.0 + shift + k, 950.0) for k in range(10)),
        live=tuple(range(1, n + 1)),
        reason="initial" if shift == 0.0 else "periodic",
    )


def angle_error(a: float, b: float) -> float:
    return abs((a - b + math.pi) % TAU - math.pi)


# -- the blob ---------------------------------------------------------------------------


@settings(deadline=None, max_examples=200)
@given(tasks())
def test_canonical_is_idempotent_and_each_field_within_its_resolution(task: TaskState) -> None:
    blob = encode_plan(task)
    c = decode_plan(blob)
    assert c is not None
    assert canonical(c) == c
    assert encode_plan(c) == blob
    assert abs(c.radius - task.radius) <= 0.05 + EPS
    for got, true in (
        (c.base_point, task.base_point),
        (c.target_xy, task.target_xy),
        *zip(c.points, task.points, strict=True),
    ):
        assert abs(got[0] - true[0]) <= 0.05 + EPS and abs(got[1] - true[1]) <= 0.05 + EPS
    assert -math.pi < c.target_heading <= math.pi
    assert angle_error(c.target_heading, task.target_heading) <= math.pi / 65536 + EPS
    assert 0.0 <= task.t - c.t < 0.01  # floored, as a frame's stamp
    assert c.assignment == tuple(sorted(task.assignment))
    assert c.live == tuple(sorted(set(task.live)))
    assert c.reason == (task.reason if task.reason in REASONS else "")
    n = len(task.track)
    picks = [task.track[i] for i in sorted({0, n // 2, n - 1})] if n else []
    assert len(c.track) == len(picks)
    for (ct, cx, cy), (tt, tx, ty) in zip(c.track, picks, strict=True):
        assert abs(ct - tt) <= 0.005 + 1e-6
        assert abs(cx - tx) <= 0.05 + EPS and abs(cy - ty) <= 0.05 + EPS
    n_live = len(set(task.live))
    stable = 9 + 5 * len(task.points) + 1 + n_live
    assert len(blob) == stable + 9 + 6 * len(picks)


def test_no_plan_is_the_empty_blob() -> None:
    assert encode_plan(None) == b""
    assert decode_plan(b"") is None
    assert canonical(None) is None


def test_a_replan_that_keeps_the_ring_changes_only_the_tail_bytes() -> None:
    a, b = encode_plan(ring_task()), encode_plan(ring_task(t=52.0, shift=7.0))
    assert len(a) == len(b)
    first_difference = next(i for i in range(len(a)) if a[i] != b[i])
    assert first_difference >= len(a) - TAIL_BYTES_3


def test_a_heading_decodes_into_minus_pi_exclusive_to_pi() -> None:
    for heading in (math.pi, -math.pi, 3 * math.pi):
        assert canonical(TaskState(target_heading=heading)).target_heading == math.pi
    assert canonical(TaskState(target_heading=-0.5)).target_heading == pytest.approx(-0.5, 1e-4)


def test_coordinates_off_the_chart_are_clamped_to_its_edge() -> None:
    c = canonical(TaskState(points=((-3.0, 7000.0),), target_xy=(-1.0, 2.0)))
    assert c.points == ((0.0, 6553.5),)
    assert c.target_xy == (0.0, 2.0)


def test_track_times_before_the_plan_are_clamped_to_it() -> None:
    c = canonical(TaskState(t=10.0, track=((9.0, 1.0, 1.0), (900.0, 2.0, 2.0))))
    assert [s[0] for s in c.track] == [10.0, 10.0 + 655.35]


@pytest.mark.parametrize(
    ("field", "task"),
    [
        ("radius", TaskState(radius=-1.0)),
        ("radius", TaskState(radius=7000.0)),
        ("t", TaskState(t=-0.5)),
        ("t", TaskState(t=2e5)),
        ("target_heading", TaskState(target_heading=math.nan)),
        ("points", TaskState(points=((math.inf, 0.0),))),
        ("assignment", TaskState(points=((1.0, 1.0),), assignment=((1, 0), (2, 0)))),
        ("assignment", TaskState(points=((1.0, 1.0),), assignment=((1, 1),))),
        ("assignment", TaskState(points=((1.0, 1.0),), assignment=((255, 0),))),
        ("live", TaskState(live=(3, 300))),
        ("points", TaskState(points=((1.0, 1.0),) * 256)),
    ],
)
def test_a_plan_that_cannot_be_encoded_raises_naming_its_field(field: str, task: TaskState) -> None:
    with pytest.raises(ValueError, match=f"^{field}:"):
        encode_plan(task)


def test_a_malformed_blob_raises() -> None:
    blob = encode_plan(ring_task())
    for n in range(1, len(blob)):
        with pytest.raises(ValueError):
            decode_plan(blob[:n])
    with pytest.raises(ValueError):
        decode_plan(blob + b"\x00")
    bad_reason = bytearray(blob)
    bad_reason[len(blob) - TAIL_BYTES_3 + 7] = len(REASONS)
    with pytest.raises(ValueError, match="reason"):
        decode_plan(bytes(bad_reason))
    unsorted = bytearray(encode_plan(TaskState(live=(1, 2))))
    unsorted[10], unsorted[11] = 2, 1
    with pytest.raises(ValueError, match="live"):
        decode_plan(bytes(unsorted))


# -- chunks -----------------------------------------------------------------------------


@given(st.integers(0, 0xFFFF))
def test_chunks_cover_the_blob_in_order_and_are_at_most_sixteen(plan_len: int) -> None:
    n = n_chunks(plan_len)
    assert n <= MAX_CHUNKS
    bounds = [chunk_bounds(plan_len, i) for i in range(n)]
    assert [a for a, _ in bounds] == [0, *(b for _, b in bounds)][:n]
    assert (bounds[-1][1] if bounds else 0) == plan_len
    assert all(0 < b - a <= chunk_size(plan_len) for a, b in bounds)
    with pytest.raises(ValueError, match="^index:"):
        chunk_bounds(plan_len, n)
    with pytest.raises(ValueError, match="^index:"):
        chunk_bounds(plan_len, -1)


def test_chunk_sizes_are_the_stated_ones() -> None:
    assert (chunk_size(0), n_chunks(0)) == (8, 0)
    assert (chunk_size(50), n_chunks(50), chunk_bounds(50, 6)) == (8, 7, (48, 50))
    assert (chunk_size(128), n_chunks(128)) == (8, 16)
    assert (chunk_size(129), n_chunks(129), chunk_bounds(129, 14)) == (9, 15, (126, 129))
    assert chunk_size(1024) == 64


def test_plan_digest_is_a_u16_of_the_blob() -> None:
    blob = encode_plan(ring_task())
    assert 0 <= plan_digest(blob) <= 0xFFFF
    assert plan_digest(blob) != plan_digest(blob[:-1] + bytes((blob[-1] ^ 1,)))


# -- sender and assembler ---------------------------------------------------------------


def sender_for(task: TaskState | None, term: int = 3, version: int = 1) -> PlanSender:
    sender = PlanSender()
    sender.update(term, version, task)
    return sender


def all_chunks(task: TaskState | None) -> list[tuple[int, bytes]]:
    blob = encode_plan(task)
    return [(i, blob[slice(*chunk_bounds(len(blob), i))]) for i in range(n_chunks(len(blob)))]


def assembled(task: TaskState | None, term: int = 3, version: int = 1) -> PlanAssembler:
    """An assembler that holds `task` complete as (term, version)."""
    asm = PlanAssembler()
    plan_len, changed, digest = sender_for(task, term, version).heartbeat_fields()
    asm.on_heartbeat(term, version, plan_len, changed, digest)
    for i, data in all_chunks(task):
        asm.on_chunk(term, version, i, data)
    assert asm.newest(term) == (version, canonical(task))
    return asm


def test_a_new_plan_marks_every_chunk_changed_and_sends_them_first() -> None:
    task = ring_task()
    sender = sender_for(task)
    plan_len, changed, digest = sender.heartbeat_fields()
    n = n_chunks(plan_len)
    assert (plan_len, changed, digest) == (
        len(encode_plan(task)),
        (1 << n) - 1,
        plan_digest(encode_plan(task)),
    )
    sent = [i for _ in range(n) for i, _ in sender.take_chunks(2 * (1 + chunk_size(plan_len)))]
    assert sorted(sent[:n]) == list(range(n))


def test_a_tail_replan_marks_only_tail_chunks_and_completes_from_them_alone() -> None:
    v1, v2 = ring_task(), ring_task(t=52.0, shift=7.0)
    sender = sender_for(v1)
    sender.update(3, 2, v2)
    plan_len, changed, digest = sender.heartbeat_fields()
    assert plan_len == len(encode_plan(v1))
    tail_start = plan_len - TAIL_BYTES_3
    marked = [i for i in range(n_chunks(plan_len)) if changed >> i & 1]
    assert marked and all(chunk_bounds(plan_len, i)[1] > tail_start for i in marked)
    assert len(marked) < n_chunks(plan_len) / 2
    # the first frames carry exactly the changed chunks
    budget = 1 + chunk_size(plan_len)
    first = [sender.take_chunks(budget)[0][0] for _ in marked]
    assert first == marked

    holder, fresh = assembled(v1), PlanAssembler()
    for asm in (holder, fresh):
        asm.on_heartbeat(3, 2, plan_len, changed, digest)
        for i, data in all_chunks(v2):
            if i in marked:
                asm.on_chunk(3, 2, i, data)
    assert holder.newest(3) == (2, canonical(v2))
    assert fresh.newest(3) is None  # holds nothing: needs every chunk
    for i, data in all_chunks(v2):
        fresh.on_chunk(3, 2, i, data)
    assert fresh.newest(3) == (2, canonical(v2))


def test_a_replan_that_skips_a_version_or_changes_length_marks_all_chunks() -> None:
    sender = sender_for(ring_task())
    sender.update(3, 3, ring_task(t=52.0, shift=7.0))  # version 2 never seen
    plan_len, changed, _ = sender.heartbeat_fields()
    assert changed == (1 << n_chunks(plan_len)) - 1
    sender.update(3, 4, ring_task(n=11, t=60.0))  # one AUV fewer: another length
    plan_len, changed, _ = sender.heartbeat_fields()
    assert changed == (1 << n_chunks(plan_len)) - 1
    sender.update(4, 5, ring_task(n=11, t=60.0))  # a new term: another plan
    assert sender.heartbeat_fields()[1] == changed


def test_the_same_version_again_changes_nothing() -> None:
    sender = sender_for(ring_task())
    plan_len, changed, digest = sender.heartbeat_fields()
    budget = 1 + chunk_size(plan_len)
    assert [sender.take_chunks(budget)[0][0] for _ in range(3)] == [0, 1, 2]
    sender.update(3, 1, ring_task())
    assert sender.heartbeat_fields() == (plan_len, changed, digest)
    assert sender.take_chunks(budget)[0][0] == 3  # the changed chunks go on, not again


@settings(deadline=None, max_examples=100)
@given(st.integers(0, 60), st.data())
def test_take_chunks_fits_the_budget_and_the_round_robin_reaches_every_chunk(
    budget: int, data: st.DataObject
) -> None:
    task = data.draw(tasks(max_points=20))
    sender = sender_for(task)
    plan_len = sender.heartbeat_fields()[0]
    n = n_chunks(plan_len)
    seen: set[int] = set()
    for _ in range(2 * MAX_CHUNKS):
        out = sender.take_chunks(budget)
        assert sum(1 + len(d) for _, d in out) <= budget
        assert len({i for i, _ in out}) == len(out)
        seen.update(i for i, _ in out)
    if budget >= 1 + chunk_size(plan_len):
        assert seen == set(range(n))


def test_after_the_changed_chunks_the_round_robin_goes_through_all_of_them() -> None:
    sender = sender_for(ring_task())
    plan_len = sender.heartbeat_fields()[0]
    n = n_chunks(plan_len)
    sender.take_chunks(n * (1 + chunk_size(plan_len)))  # every changed chunk sent
    one = 1 + chunk_size(plan_len)
    assert sorted(sender.take_chunks(one)[0][0] for _ in range(n)) == list(range(n))


@settings(deadline=None, max_examples=100)
@given(tasks(max_points=30), st.data())
def test_assembly_completes_from_any_order_of_chunks_once_all_came(
    task: TaskState, data: st.DataObject
) -> None:
    plan_len, changed, digest = sender_for(task, 5, 9).heartbeat_fields()
    chunks = all_chunks(task)
    heard = data.draw(st.lists(st.sampled_from(chunks), max_size=40) if chunks else st.just([]))
    asm = PlanAssembler()
    asm.on_heartbeat(5, 9, plan_len, changed, digest)
    for i, chunk in heard:
        asm.on_chunk(5, 9, i, chunk)
    complete = {i for i, _ in heard} == set(range(len(chunks)))
    assert asm.newest(5) == ((9, canonical(task)) if complete else None)
    assert asm.newest(4) is None
    assert asm.stats["digest_mismatch"] == 0


@settings(deadline=None, max_examples=50)
@given(tasks(max_points=20), st.lists(st.booleans(), min_size=200, max_size=200))
def test_a_follower_losing_frames_gets_the_plan_from_the_round_robin(
    task: TaskState, losses: list[bool]
) -> None:
    sender, asm = sender_for(task), PlanAssembler()
    heard: set[int] = set()
    for lost in losses:  # one leader frame a cycle, lost or heard whole
        plan_len, changed, digest = sender.heartbeat_fields()
        chunks = sender.take_chunks(2 * (1 + chunk_size(plan_len)))
        if lost:
            continue
        asm.on_heartbeat(3, 1, plan_len, changed, digest)
        for i, d in chunks:
            asm.on_chunk(3, 1, i, d)
            heard.add(i)
    if heard == set(range(n_chunks(plan_len))):
        assert asm.newest(3) == (1, canonical(task))
    else:
        assert asm.newest(3) is None
    if not any(losses[:MAX_CHUNKS]):  # 2 chunks a frame: 8 frames in a row carry them all
        assert asm.newest(3) is not None


def test_an_empty_plan_is_complete_at_once() -> None:
    asm = PlanAssembler()
    asm.on_heartbeat(2, 7, *sender_for(None).heartbeat_fields())
    assert asm.newest(2) == (7, None)
    assert sender_for(None).take_chunks(100) == []


def test_a_blob_with_the_wrong_digest_is_discarded() -> None:
    task = ring_task()
    plan_len, changed, digest = sender_for(task).heartbeat_fields()
    asm = PlanAssembler()
    asm.on_heartbeat(3, 1, plan_len, changed, digest ^ 1)
    for i, data in all_chunks(task):
        asm.on_chunk(3, 1, i, data)
    assert asm.newest(3) is None
    assert asm.stats["digest_mismatch"] == 1


def test_a_wrong_base_is_caught_by_the_digest_and_the_plan_then_taken_whole() -> None:
    leaders_v1 = ring_task()
    followers_v1 = dataclasses.replace(leaders_v1, radius=51.0)  # same length, other bytes
    v2 = ring_task(t=52.0, shift=7.0)
    sender = sender_for(leaders_v1)
    sender.update(3, 2, v2)
    plan_len, changed, digest = sender.heartbeat_fields()
    asm = assembled(followers_v1)
    asm.on_heartbeat(3, 2, plan_len, changed, digest)
    for i, data in all_chunks(v2):
        if changed >> i & 1:
            asm.on_chunk(3, 2, i, data)
    assert asm.newest(3) == (1, canonical(followers_v1))
    assert asm.stats["digest_mismatch"] == 1
    asm.on_heartbeat(3, 2, plan_len, changed, digest)  # the next frame's heartbeat
    unchanged = [(i, data) for i, data in all_chunks(v2) if not changed >> i & 1]
    for i, data in unchanged[:-1]:  # the changed chunks heard already are kept
        asm.on_chunk(3, 2, i, data)
    assert asm.newest(3) == (1, canonical(followers_v1))
    assert asm.stats["digest_mismatch"] == 1
    asm.on_chunk(3, 2, *unchanged[-1])
    assert asm.newest(3) == (2, canonical(v2))


def test_a_blob_that_does_not_decode_is_discarded() -> None:
    blob = encode_plan(ring_task())[:-1]  # a digest that matches, a blob that does not parse
    asm = PlanAssembler()
    asm.on_heartbeat(3, 1, len(blob), (1 << n_chunks(len(blob))) - 1, plan_digest(blob))
    for i in range(n_chunks(len(blob))):
        asm.on_chunk(3, 1, i, blob[slice(*chunk_bounds(len(blob), i))])
    assert asm.newest(3) is None
    assert asm.stats["malformed"] == 1


def test_chunks_of_the_wrong_length_or_plan_are_ignored_and_counted() -> None:
    task = ring_task()
    plan_len, changed, digest = sender_for(task).heartbeat_fields()
    asm = PlanAssembler()
    asm.on_chunk(3, 1, 0, b"12345678")  # before any heartbeat
    asm.on_heartbeat(3, 1, plan_len, changed, digest)
    asm.on_chunk(3, 1, 0, b"1234567")
    asm.on_chunk(3, 1, MAX_CHUNKS, b"12345678")
    asm.on_chunk(3, 2, 0, b"12345678")  # another version
    assert asm.stats["chunk_bad_length"] == 2
    assert asm.stats["chunk_ignored"] == 2
    for i, data in all_chunks(task):
        asm.on_chunk(3, 1, i, data)
    assert asm.newest(3) == (1, canonical(task))


def test_an_older_heartbeat_neither_replaces_the_plan_nor_the_assembly() -> None:
    v1, v2 = ring_task(), ring_task(t=52.0, shift=7.0)
    asm = assembled(v2, version=2)
    asm.on_heartbeat(3, 1, *sender_for(v1).heartbeat_fields())
    for i, data in all_chunks(v1):
        asm.on_chunk(3, 1, i, data)
    assert asm.newest(3) == (2, canonical(v2))
    # a newer term's plan replaces it once complete, and the old term is no longer held
    asm.on_heartbeat(4, 1, *sender_for(v1, 4, 1).heartbeat_fields())
    assert asm.newest(3) == (2, canonical(v2))
    for i, data in all_chunks(v1):
        asm.on_chunk(4, 1, i, data)
    assert asm.newest(4) == (1, canonical(v1))
    assert asm.newest(3) is None
