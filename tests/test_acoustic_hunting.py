"""Hunting on information seconds old (issue 31, part 3): each rule alone, with its control.

Over an acoustic channel a neighbour's report is a cycle old, the leader's plan takes
cycles to cross and the target fix comes once a cycle. The agents answer with: a
keep-out that grows with a report's age, the sonar's own contacts of the other AUVs,
a leader that holds a refining replan while its plan is still on its way, a plan of
one's own until the leader's first arrives, periodic replans tied to the cycle and a
TDMA guard that covers the mission area rather than the modem's range.
"""

from __future__ import annotations

import contextlib
import dataclasses
import math

import pytest

from agents.auv import AuvAgent
from agents.messages import AuvState, Contact, Observation
from agents.planner.planner import Planner
from agents.planner.types import NeighbourTrack
from swarm.lab.acoustic_study import overrides
from swarm.mission.comms import CommsSection
from swarm.mission.paths import CONFIGS
from swarm.mission.scenario import load_scenario
from swarm.mission.wiring import (
    PLAN_HOLD_CYCLES,
    REPLAN_CYCLES,
    agent_params,
    sonar_sees_auvs,
    world_setup,
)
from world.simulation import World

FRAMES = overrides("unet-1024", "tdma", "frames")


def _agent(over: dict | None = None, auv_id: int = 2) -> AuvAgent:
    loaded = load_scenario(CONFIGS / "table1.toml", over or {})
    return AuvAgent(agent_params(loaded.config, auv_id, "proposed", 1, False), loaded.chart)


def _obs(t: float, x: float = 100.0, y: float = 100.0, *contacts: Contact) -> Observation:
    return Observation(int(round(t * 10)), t, x, y, 0.0, 1.0, 0.0, contacts)


# --- the keep-out round a stale report -------------------------------------------------
def test_keep_out_grows_with_a_reports_age_past_the_grace_and_stops_at_the_cap() -> None:
    agent = _agent()
    planner: Planner = agent.planner
    c = planner.config
    assert planner.stale_margin(0.0) == planner.stale_margin(c.neighbour_drift_grace_s) == 0.0
    assert planner.stale_margin(c.neighbour_drift_grace_s + 4.0) == pytest.approx(
        4.0 * c.neighbour_drift_m_s
    )
    assert planner.stale_margin(1e6) == c.neighbour_drift_cap_m
    fresh = NeighbourTrack(3, 110.0, 100.0, 0.0, 1.0, 0.0)
    stale = dataclasses.replace(fresh, age_s=10.0)
    keep = planner._neighbour_set(100.0, 100.0, [fresh, stale]).keep_out
    assert keep[0] == c.r_d_m and keep[1] == pytest.approx(c.r_d_m + planner.stale_margin(10.0))


def test_the_target_keep_out_grows_with_its_estimates_age() -> None:
    agent = _agent(FRAMES)
    for t in range(0, 14):
        agent._measure(float(t), 150.0 + t, 100.0, 0.5)
    agent.on_observation(_obs(13.0), 13.0)

    def target_radius(now: float) -> float:
        seen: list = []
        agent.planner.plan = lambda *a, **k: seen.append(a[7]) or _Stop()  # obstacles
        with contextlib.suppress(_Stop.Raised):
            agent._plan(_obs(now), now)
        (tgt,) = [o for o in seen[0] if not o.guide_round]
        return tgt.radius

    base = agent.p.target_radius + agent.planner.config.target_margin_m
    assert target_radius(13.5) == pytest.approx(base)
    assert target_radius(23.0) == pytest.approx(base + agent.planner.stale_margin(10.0))


class _Stop:
    """Stands in for a plan: ends `_plan` once the planner's inputs are captured."""

    class Raised(Exception):
        pass

    def __getattr__(self, name: str) -> object:
        raise _Stop.Raised


# --- the sonar's view of the other AUVs ------------------------------------------------
def test_the_sonar_reports_live_auvs_only_where_told() -> None:
    lan = load_scenario(CONFIGS / "table1.toml")
    water = load_scenario(CONFIGS / "table1.toml", FRAMES)
    assert not sonar_sees_auvs(lan.config) and sonar_sees_auvs(water.config)
    forced = load_scenario(CONFIGS / "table1.toml", {"sensing": {"sonar_sees_auvs": "on"}})
    assert sonar_sees_auvs(forced.config)

    def auv_contacts(loaded) -> list[tuple[int, int]]:
        w = World(world_setup(loaded, 1))
        # put AUV 2 10 m ahead of AUV 1 on its heading
        i, j = w.index[1], w.index[2]
        w.x[j] = w.x[i] + 10.0 * math.cos(w.phi[i])
        w.y[j] = w.y[i] + 10.0 * math.sin(w.phi[i])
        return [(s.auv_id, c[1]) for s in w.sense() for c in s.contacts if c[0] == "auv"]

    assert auv_contacts(lan) == []
    seen = auv_contacts(water)
    assert (1, 2) in seen and all(a != b for a, b in seen)  # never itself


def test_a_neighbour_is_planned_round_from_its_newest_fix() -> None:
    agent = _agent(FRAMES)
    members = sorted(agent._members - {agent.id})
    nid = members[0]
    report = AuvState(10.0, 120.0, 100.0, 0.0, 1.0)
    agent.neighbours[nid] = (report, 10.0)
    # the sonar sees it later, elsewhere (its report was a cycle old)
    agent.on_observation(
        _obs(14.0, 100.0, 100.0, Contact("auv", nid, 118.0, 110.0, 0.0, 1.0, 1.0)), 14.0
    )
    (track,) = agent._neighbour_tracks(100.0, 100.0, 15.0)
    assert (track.x, track.y, track.age_s) == pytest.approx((118.0, 111.0, 1.0))
    assert track.heading == pytest.approx(math.pi / 2)
    # a newer report wins over an older contact
    agent.neighbours[nid] = (AuvState(14.5, 121.0, 100.0, 0.0, 1.0), 14.5)
    (track,) = agent._neighbour_tracks(100.0, 100.0, 15.0)
    assert (track.x, track.y) == pytest.approx((121.5, 100.0))
    # an AUV that is not a member is not a neighbour, whatever the sonar says
    agent.on_observation(
        _obs(15.0, 100.0, 100.0, Contact("auv", 99, 105.0, 100.0, 0.0, 0.0, 1.0)), 15.0
    )
    assert [t.id for t in agent._neighbour_tracks(100.0, 100.0, 15.0)] == [nid]


# --- the leader's plan on its way -------------------------------------------------------
def test_the_frame_protocols_timings_are_counted_in_cycles() -> None:
    loaded = load_scenario(CONFIGS / "table1.toml", FRAMES)
    lan = agent_params(load_scenario(CONFIGS / "table1.toml").config, 2, "proposed", 1, False)
    p = agent_params(loaded.config, 2, "proposed", 1, False)
    c = loaded.config.comms
    cycle = c.slot_s(c.profile()) * (len(loaded.config.auvs) + 1)  # and the surface node
    assert lan.plan_hold_s == 0.0 and not lan.provisional_plan
    assert p.plan_hold_s == pytest.approx(PLAN_HOLD_CYCLES * cycle)
    assert p.hunting.period_s == pytest.approx(max(lan.hunting.period_s, REPLAN_CYCLES * cycle))
    assert p.provisional_plan


def test_a_refining_replan_waits_while_the_plan_is_on_its_way_and_a_failure_does_not() -> None:
    agent = _agent(FRAMES, auv_id=1)
    hunt = agent.hunt
    for t in range(0, 40):
        hunt.observe_target(float(t), 300.0 - t, 200.0)
    states = {i: (100.0 + 10 * i, 100.0, 0.0, 1.0, 0.0) for i in (1, 2, 3, 4, 5)}
    live = tuple(states)
    first = hunt.plan(39.0, states, live, None)
    assert first is not None and first.reason == "initial"
    later = 39.0 + hunt.config.period_s + 1.0
    assert hunt.plan(later, states, live, first, hold_refining=True) is None
    assert hunt.plan(later, states, live, first).reason == "periodic"  # the control
    fewer = {i: s for i, s in states.items() if i != 5}
    failed = hunt.plan(later, fewer, tuple(fewer), first, hold_refining=True)
    assert failed is not None and failed.reason == "failure"


def test_the_plan_is_in_flight_until_a_majority_holds_it_or_the_hold_runs_out() -> None:
    agent = _agent(FRAMES, auv_id=1)

    class Raft:
        task_version, acked_version = 3, 2
        task = type("T", (), {"t": 50.0})()

    agent.raft = Raft()  # type: ignore[assignment]
    assert agent._plan_in_flight(51.0)
    assert not agent._plan_in_flight(50.0 + agent.p.plan_hold_s)  # held long enough
    Raft.acked_version = 3
    assert not agent._plan_in_flight(51.0)  # a majority holds it


def test_before_the_first_plan_an_auv_heads_for_its_own_plans_point() -> None:
    water, lan = _agent(FRAMES), _agent()
    for agent in (water, lan):
        for t in range(0, 20):
            agent._measure(float(t), 300.0 - t, 200.0, 0.5)
        agent.obs = _obs(20.0)
    g_lan = lan._choose_goal(_obs(20.0), 20.0)
    g_water = water._choose_goal(_obs(20.0), 20.0)
    own = water._provisional
    assert own is not None and water.raft.task is None
    point = own.point_for(water.id)
    assert point is not None and g_water is not None
    # on the LAN it tracks the target until the plan comes (the paper's fallback)
    assert g_lan is not None and g_lan.xy != g_water.xy
    assert lan._provisional is None


# --- the TDMA guard --------------------------------------------------------------------
def test_the_tdma_guard_covers_the_mission_area_not_the_modems_range() -> None:
    loaded = load_scenario(CONFIGS / "table1.toml", FRAMES)
    c, chart = loaded.config.comms, loaded.chart
    p = c.profile()
    assert c.guard_range_m == pytest.approx(math.hypot(chart.width, chart.height), abs=0.1)
    assert c.guard_range_m < p.max_range_m
    bare = CommsSection(modem="unet-1024", mac="tdma")
    assert bare.guard_m(p) == p.max_range_m and c.slot_s(p) < bare.slot_s(p)
    fixed = load_scenario(
        CONFIGS / "table1.toml", {"comms": {**FRAMES["comms"], "guard_range_m": 1500.0}}
    )
    assert fixed.config.comms.guard_range_m == 1500.0


# --- the movers the sonar sees, shared in the frames --------------------------------------
def test_a_frame_carries_the_movers_its_sender_sees_when_there_is_room() -> None:
    from agents.comms.link import FrameLink, SharedObstacle
    from agents.consensus import ConsensusConfig, RaftNode

    key, members = b"k" * 32, (1, 2, 3)
    node = RaftNode(1, members, ConsensusConfig(), seed=1)
    fast = SharedObstacle(9.8, 150.0, 160.0, 5.6, 0.0, 3.0)
    old = SharedObstacle(-20.0, 150.0, 160.0, 5.6, 0.0, 3.0)  # too old for a frame
    me = AuvState(10.0, 100.0, 100.0, 0.0, 1.0)
    roomy = FrameLink(1, members, key, 56, 30.0)
    _, msgs = FrameLink(2, members, key, 56, 30.0).receive(
        roomy.compose(10.0, me, node, [fast, old]), 10.5
    )
    (got,) = [m for m in msgs if isinstance(m, SharedObstacle)]
    assert (got.x, got.y, got.vx, got.radius) == pytest.approx((150.0, 160.0, 5.6, 3.0))
    assert got.t == pytest.approx(9.8, abs=0.06)
    tight = FrameLink(1, members, key, 19 + 8, 30.0)  # room for 8 B, an obstacle takes 9
    _, msgs = FrameLink(2, members, key, 56, 30.0).receive(
        tight.compose(10.0, me, node, [fast]), 10.5
    )
    assert not [m for m in msgs if isinstance(m, SharedObstacle)]
    assert tight.stats["obstacles_deferred"] == 1


def test_an_auv_avoids_a_mover_others_report_until_its_own_sonar_sees_it_or_it_is_old() -> None:
    from agents.comms.link import SharedObstacle

    agent = _agent(FRAMES)
    other = sorted(agent._members - {agent.id})[0]
    agent.on_message(other, AuvState(20.0, 300.0, 300.0, 0.0, 1.0), 20.0)
    agent.on_message(other, SharedObstacle(20.0, 150.0, 100.0, -5.0, 0.0, 3.0), 20.0)
    agent.neighbours.clear()
    (ob,) = agent._reported_obstacles(22.0, [])
    assert (ob.x, ob.y, ob.vx) == pytest.approx((140.0, 100.0, -5.0))
    assert ob.radius == pytest.approx(3.0 + agent.planner.stale_margin(2.0))
    # the AUV's own contact of it, near where the report puts it, wins
    from agents.planner.types import ObstacleTrack

    assert agent._reported_obstacles(22.0, [ObstacleTrack(141.0, 100.0, -5.0, 0.0, 3.0)]) == []
    assert agent._reported_obstacles(20.0 + agent.p.reported_obstacle_s + 0.1, []) == []
    # the sender's next frame replaces what its last one reported
    agent.on_message(other, AuvState(27.0, 300.0, 300.0, 0.0, 1.0), 27.0)
    assert agent._reported_obstacles(27.5, []) == []
    # and what its own sonar sees of movers goes in its own frame, fastest first
    slow = Contact("obstacle", 1, 120.0, 100.0, 0.1, 0.0, 2.0)
    quick = Contact("obstacle", 2, 130.0, 100.0, 0.0, -4.0, 2.0)
    mid = Contact("obstacle", 3, 140.0, 100.0, 1.0, 0.0, 2.0)
    agent.obs = _obs(30.0, 100.0, 100.0, slow, quick, mid)
    assert [(o.x, o.vy) for o in agent.shared_obstacles(30.0)] == [(130.0, -4.0), (140.0, 0.0)]
    assert _agent().p.reported_obstacle_s == 0.0  # on the LAN nothing is reported
