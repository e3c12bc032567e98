"""The bus-independent fault model, schedules and the [[faults]] parser."""

from __future__ import annotations

import numpy as np
import pytest

from swarm.net.faults import (
    FaultEvent,
    FaultModel,
    FaultSchedule,
    LinkFaults,
    parse_fault_event,
    parse_fault_events,
)

N = 20_000


def sample(model: FaultModel, n: int = N, src: int = 1, dst: int = 2) -> list[list[float]]:
    return [model.deliveries(src, dst, 10.0) for _ in range(n)]


def test_clean_link_delivers_once_after_latency() -> None:
    m = FaultModel(0, LinkFaults(latency_s=0.25))
    assert m.deliveries(1, 2, 3.0) == [3.25]


def test_loss_rate_matches_with_a_seed() -> None:
    out = sample(FaultModel(1, LinkFaults(loss=0.3)))
    dropped = sum(1 for d in out if not d) / N
    assert abs(dropped - 0.3) < 4 * np.sqrt(0.3 * 0.7 / N)


def test_duplicate_rate_and_independent_delays() -> None:
    out = sample(FaultModel(2, LinkFaults(latency_s=0.1, jitter_s=0.05, duplicate=0.2)))
    doubled = [d for d in out if len(d) == 2]
    assert abs(len(doubled) / N - 0.2) < 4 * np.sqrt(0.2 * 0.8 / N)
    assert all(len(d) in (1, 2) for d in out)
    assert sum(1 for a, b in doubled if a != b) == len(doubled)


def test_latency_and_jitter_bounds() -> None:
    out = np.array([d[0] for d in sample(FaultModel(3, LinkFaults(latency_s=0.2, jitter_s=0.05)))])
    delay = out - 10.0
    assert delay.min() >= 0.15 - 1e-12 and delay.max() <= 0.25 + 1e-12
    assert abs(delay.mean() - 0.2) < 0.002 and delay.std() > 0.02


def test_jitter_never_delivers_before_sending() -> None:
    out = np.array([d[0] for d in sample(FaultModel(4, LinkFaults(latency_s=0.01, jitter_s=0.1)))])
    assert out.min() == 10.0 and (out == 10.0).mean() > 0.3


def test_reorder_holds_back_a_share_of_copies() -> None:
    f = LinkFaults(latency_s=0.1, reorder=0.25, reorder_delay_s=0.4)
    delay = np.array([d[0] for d in sample(FaultModel(5, f))]) - 10.0
    late = delay > 0.1 + 1e-12
    assert abs(late.mean() - 0.25) < 4 * np.sqrt(0.25 * 0.75 / N)
    assert delay.max() < 0.5


def test_same_seed_same_answers_other_seed_differs() -> None:
    f = LinkFaults(latency_s=0.1, jitter_s=0.1, loss=0.3, duplicate=0.1, reorder=0.2)
    assert sample(FaultModel(9, f), 500) == sample(FaultModel(9, f), 500)
    assert sample(FaultModel(9, f), 500) != sample(FaultModel(10, f), 500)


def test_partition_blocks_between_groups_and_bridges_stay_connected() -> None:
    m = FaultModel(0)
    m.partition([{1, 2}, {3, 4}])
    assert m.deliveries(1, 3, 0.0) == [] and m.deliveries(4, 2, 0.0) == []
    assert m.deliveries(1, 2, 0.0) == [0.0] and m.deliveries(3, 4, 0.0) == [0.0]
    assert m.deliveries(5, 1, 0.0) and m.deliveries(3, 5, 0.0)  # 5 is in no group
    assert not m.can_talk(2, 3) and m.can_talk(2, 5) and m.partitioned
    m.heal()
    assert m.deliveries(1, 3, 0.0) == [0.0] and not m.partitioned
    with pytest.raises(ValueError, match="node 2"):
        m.partition([{1, 2}, {2, 3}])


def test_new_partition_replaces_old() -> None:
    m = FaultModel(0)
    m.partition([{1}, {2, 3}])
    m.partition([{1, 2}, {3}])
    assert m.deliveries(1, 2, 0.0) and not m.deliveries(2, 3, 0.0)


def test_crashed_node_neither_sends_nor_receives() -> None:
    m = FaultModel(0)
    m.crash(2)
    assert not m.is_up(2) and m.is_up(1) and m.down == {2}
    assert m.deliveries(1, 2, 0.0) == [] and m.deliveries(2, 1, 0.0) == []
    assert m.deliveries(1, 3, 0.0) == [0.0]
    m.restart(2)
    assert m.is_up(2) and m.deliveries(1, 2, 0.0) == [0.0]


def test_per_link_faults_are_directed() -> None:
    m = FaultModel(0, LinkFaults(latency_s=0.1))
    m.set_link(1, 2, LinkFaults(loss=1.0))
    assert m.deliveries(1, 2, 0.0) == [] and m.deliveries(2, 1, 0.0) == [0.1]
    m.set_link(1, 2, None)
    assert m.deliveries(1, 2, 0.0) == [0.1]
    m.set_link(1, 2, LinkFaults(loss=1.0))
    m.clear_links()
    assert m.link(1, 2) == m.default


def test_link_faults_reject_out_of_range() -> None:
    with pytest.raises(ValueError, match="loss"):
        LinkFaults(loss=1.5)
    with pytest.raises(ValueError, match="latency_s"):
        LinkFaults(latency_s=-0.1)


# --- schedules -------------------------------------------------------------------------
def test_schedule_sorts_and_releases_each_event_once() -> None:
    evs = [
        FaultEvent(5.0, "heal"),
        FaultEvent(1.0, "crash", {"node": 1}),
        FaultEvent(5.0, "restart", {"node": 1}),
    ]
    s = FaultSchedule(evs)
    assert [e.t for e in s.events] == [1.0, 5.0, 5.0] and s.next_time == 1.0
    assert s.due(0.5) == []
    assert [e.action for e in s.due(1.0)] == ["crash"]
    assert [e.action for e in s.due(9.0)] == ["heal", "restart"]  # stable for equal times
    assert s.due(10.0) == [] and s.next_time == float("inf")
    s.reset()
    assert len(s.due(10.0)) == 3


def test_apply_every_action() -> None:
    m = FaultModel(0, LinkFaults(latency_s=0.05))
    tables = [
        {"at_s": 0, "action": "link", "loss": 0.2, "latency_s": 0.1},
        {"at_s": 1, "action": "link", "src": 1, "dst": 2, "loss": 1.0},
        {"at_s": 10, "action": "crash", "node": 1},
        {"at_s": 20, "action": "restart", "node": 1},
        {"at_s": 30.0, "action": "partition", "groups": [[1, 2], [3, 4, 5]]},
        {"at_s": 40, "action": "heal"},
    ]
    s = FaultSchedule(parse_fault_events(tables))
    for e in s.due(1.0):
        s.apply(m, e)
    assert m.default == LinkFaults(latency_s=0.1, loss=0.2)
    assert m.link(1, 2) == LinkFaults(latency_s=0.1, loss=1.0)  # only the named fields change
    for e in s.due(10.0):
        s.apply(m, e)
    assert not m.is_up(1)
    for e in s.due(30.0):
        s.apply(m, e)
    assert m.is_up(1) and not m.can_talk(2, 3)
    for e in s.due(40.0):
        s.apply(m, e)
    assert m.can_talk(2, 3)


def test_parser_accepts_the_documented_forms() -> None:
    e = parse_fault_event({"at_s": 30.0, "action": "partition", "groups": [[1, 2], [3, 4, 5]]})
    assert e == FaultEvent(30.0, "partition", {"groups": ((1, 2), (3, 4, 5))})
    assert parse_fault_event({"at_s": 40, "action": "heal"}) == FaultEvent(40.0, "heal", {})
    assert parse_fault_event({"at_s": 10, "action": "crash", "node": 1}).args == {"node": 1}


@pytest.mark.parametrize(
    ("table", "words"),
    [
        ({"action": "heal"}, ["'at_s'", "seconds"]),
        ({"at_s": -1, "action": "heal"}, ["at_s", ">= 0"]),
        ({"at_s": "soon", "action": "heal"}, ["at_s", "'soon'"]),
        ({"at_s": 1}, ["'action'", '"partition"']),
        ({"at_s": 1, "action": "explode"}, ["action", "'explode'", '"crash"']),
        ({"at_s": 1, "action": "heal", "node": 2}, ["faults[0].node", "unknown key", "heal"]),
        ({"at_s": 1, "action": "crash"}, ["'node'", "integer"]),
        ({"at_s": 1, "action": "crash", "node": "one"}, ["node", "integer", "'one'"]),
        ({"at_s": 1, "action": "crash", "node": True}, ["node", "integer"]),
        ({"at_s": 1, "action": "partition"}, ["groups", "lists of integer"]),
        ({"at_s": 1, "action": "partition", "groups": [1, 2]}, ["groups[0]", "list"]),
        ({"at_s": 1, "action": "partition", "groups": [[1, 2], [2, 3]]}, ["groups[1]", "node 2"]),
        ({"at_s": 1, "action": "link"}, ["at least one of", "loss"]),
        ({"at_s": 1, "action": "link", "loss": 1.5}, ["faults[0].loss", "between 0 and 1"]),
        ({"at_s": 1, "action": "link", "src": 1, "loss": 0.1}, ["'src' and 'dst'"]),
        ({"at_s": 1, "action": "link", "latency": 0.1}, ["latency", "unknown key", "latency_s"]),
    ],
)
def test_parser_errors_name_key_and_expectation(table: dict, words: list[str]) -> None:
    with pytest.raises(ValueError) as err:
        parse_fault_events([table])
    msg = str(err.value)
    assert msg.startswith("faults[0]")
    for w in words:
        assert w in msg, (w, msg)


def test_parser_rejects_non_list() -> None:
    with pytest.raises(ValueError, match="list of"):
        parse_fault_events({"at_s": 1})  # type: ignore[arg-type]


def test_transport_events_keep_latency_but_are_never_lost() -> None:
    """Liveliness changes ride the transport: no injected loss, but no crossing a partition."""
    model = FaultModel(3, LinkFaults(latency_s=0.2, loss=1.0))
    assert model.deliveries(1, 2, 0.0) == []
    assert model.transport_delivery(1, 2, 0.0) == pytest.approx(0.2)
    model.partition([[1], [2, 3]])
    assert model.transport_delivery(1, 2, 0.0) is None
    assert model.transport_delivery(2, 3, 0.0) == pytest.approx(0.2)
    model.crash(3)
    assert model.transport_delivery(2, 3, 0.0) is None
