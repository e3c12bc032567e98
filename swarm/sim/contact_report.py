"""A collision's cause as the run's JSON reports it: the world's truth plus what the AUV knew.

The world explains a contact from the truth (`world.contact_causes`); whether
the AUV could have avoided it also depends on what its agent knew then, which
only the in-process runner can read (the agents live in its process). The
agents keep changing after a contact, so the runner calls `cause_dict` as soon
as it sees the collision, right after the world's step, and keeps the dict.

known_by draws from "sonar" (the body lay in the AUV's sonar cone a second
before or at contact, its last observation had a contact of it, or it keeps
the body from a recent sonar contact: a remembered hull, a live AUV seen),
"messages" (a neighbour whose state reached the AUV at any time: its place is
known from its last report, whether the agent still uses it or not; an obstacle
another AUV's frame reported; a target estimate younger than target_stale_s) and
"chart" (rock, with static_map "chart").
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import fields
from typing import Any

from agents.auv import AuvAgent
from world.contact_causes import CLOSING_MPS, ContactCause
from world.simulation import World

_BODY = {"auv-auv": "auv", "auv-hull": "auv"}  # whats whose `other` is an AUV index
_OWN = ("t", "mirror")  # fields the dict leaves out (t is the event's)


def cause_dict(world: World, cause: ContactCause, agents: Mapping[int, AuvAgent]) -> dict[str, Any]:
    """The JSON `cause` of one collision: ids for indices, floats to 3 decimals, and
    known_by / known / auv_caused / avoidable from the agents as they are now.

    For two live AUVs the contact is caused if either side qualifies; `auv` is the side
    that does, the faster closer first (the world's own order)."""
    side = cause
    known_by = knowledge(world, cause, agents)
    caused = _caused(cause, known_by)
    if not caused and cause.mirror is not None:
        mirror_known = knowledge(world, cause.mirror, agents)
        if _caused(cause.mirror, mirror_known):
            side, known_by, caused = cause.mirror, mirror_known, True
    out: dict[str, Any] = {}
    for f in fields(side):
        if f.name in _OWN:
            continue
        v = getattr(side, f.name)
        out[f.name] = round(v, 3) + 0.0 if isinstance(v, float) else v  # + 0.0: no -0.0
    out["auv"] = world.ids[side.auv]
    if side.what in _BODY and side.other is not None:
        out["other"] = world.ids[side.other]
    out["known_by"] = known_by
    out["known"] = bool(known_by)
    out["auv_caused"] = caused
    out["avoidable"] = (
        bool(side.auv_alive and {"sonar", "messages"} & set(known_by) and side.free_direction)
        if side.what == "target-auv"
        else None
    )
    return out


def _caused(c: ContactCause, known_by: list[str]) -> bool:
    """The AUV drove at a body it knew of. A failed AUV no longer steers: never caused."""
    return bool(c.auv_alive and c.auv_moving and c.auv_closing_mps > CLOSING_MPS and known_by)


def knowledge(world: World, c: ContactCause, agents: Mapping[int, AuvAgent]) -> list[str]:
    """Where the AUV's agent had the other body from, now (sorted; empty: it did not)."""
    agent = agents.get(world.ids[c.auv])
    now = world.t
    by: set[str] = set()
    if c.in_sonar_before or c.in_sonar_now:
        by.add("sonar")
    if agent is None:
        return sorted(by)
    p = agent.p
    contacts = agent.obs.contacts if agent.obs is not None else ()
    if c.what == "auv-rock":
        if p.static_map == "chart":
            by.add("chart")
    elif c.what in _BODY:
        assert c.other is not None
        oid = world.ids[c.other]
        hull = agent._hulls.get(oid)
        seen = agent._sonar_auvs.get(oid)
        if (
            any(k.kind in ("hull", "auv") and k.id == oid for k in contacts)
            or (hull is not None and now - hull[0] <= p.hull_memory_s)
            or (seen is not None and now - seen[0] <= p.neighbour_stale_s)
        ):
            by.add("sonar")
        if oid in agent._last_heard:  # its state reached the AUV (however long ago)
            by.add("messages")
    elif c.what == "auv-obstacle":
        if any(k.kind == "obstacle" and k.id == c.other for k in contacts):
            by.add("sonar")
        if _reported(world, c, agent):
            by.add("messages")
    elif c.what == "target-auv":
        if any(k.kind == "target" for k in contacts):
            by.add("sonar")
        est = agent.target
        if est is not None and now - est.t <= p.target_stale_s:
            by.add("messages")
    return sorted(by)


def _reported(world: World, c: ContactCause, agent: AuvAgent) -> bool:
    """Whether another AUV's frame reported the obstacle: a report young enough to be
    avoided whose dead-reckoned keep-out (as the agent's planner grows it) covers it."""
    assert c.other is not None
    ox, oy = float(world.obstacles.x[c.other]), float(world.obstacles.y[c.other])
    for sender, reports in agent._heard_obstacles.items():
        if sender == agent.id:
            continue
        for r in reports:
            age = world.t - r.t
            if not 0.0 <= age <= agent.p.reported_obstacle_s:
                continue
            reach = r.radius + agent.planner.stale_margin(age)
            if math.hypot(r.x + r.vx * age - ox, r.y + r.vy * age - oy) <= reach:
                return True
    return False
