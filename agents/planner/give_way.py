"""Giving way while holding a point: an AUV at rest moves out of a mover's path.

The DWA keeps a moving AUV off every mover's predicted path, but an AUV that has
reached its point (or has none) holds still without planning, and a mover (a
dynamic obstacle, the target, another AUV) that walks into it finds it waiting
there. The fuzzer's runs showed both: an AUV holding its ring slot while a slow
obstacle closed on it for ten seconds, and the target driving into AUVs holding
their slots in its way. So a holding AUV looks `watch_s` ahead; when a mover's
constant-velocity track comes inside its keep-out of the AUV's point, the AUV
steps aside: to the point off the track by the keep-out and a margin, on the
side it already lies (on the mover's right when it sits on the track, as the
paper's AUVs pass each other on the right). The DWA takes it there and keeps
every other constraint.
"""

from __future__ import annotations

import math

import numpy as np

from agents.planner.dwa import MovingSet


def threat(
    x: float, y: float, movers: MovingSet, watch_s: float
) -> tuple[int, float, float] | None:
    """The mover that comes inside its keep-out of (x, y) soonest within `watch_s`.

    (index, time it enters, its closest approach's distance), or None when none does.
    """
    if not movers.size:
        return None
    mx, my, vx, vy, keep_out = movers.state
    px, py = x - mx, y - my  # the point, seen from each mover
    speed2 = vx * vx + vy * vy
    moving = speed2 > 1e-12
    t_close = np.where(moving, (px * vx + py * vy) / np.where(moving, speed2, 1.0), 0.0)
    t_close = np.clip(t_close, 0.0, watch_s)
    closest = np.hypot(px - vx * t_close, py - vy * t_close)
    hit = closest < keep_out
    if not hit.any():
        return None
    # The time it enters the keep-out: the smaller root of |p - v t| = keep_out.
    b = px * vx + py * vy
    disc = np.maximum(b * b - speed2 * (px * px + py * py - keep_out * keep_out), 0.0)
    enter = np.where(moving, (b - np.sqrt(disc)) / np.where(moving, speed2, 1.0), 0.0)
    enter = np.where(hit, np.maximum(enter, 0.0), np.inf)
    k = int(np.argmin(enter))
    return k, float(enter[k]), float(closest[k])


def step_aside(x: float, y: float, movers: MovingSet, k: int, margin: float) -> tuple[float, float]:
    """The point off mover k's track, keep-out plus `margin` from it, on the AUV's side."""
    mx, my, vx, vy, keep_out = movers.state[:, k]
    speed = math.hypot(vx, vy)
    if speed < 1e-9:  # a body at rest inside the keep-out: straight away from it
        away = math.atan2(y - my, x - mx)
        gap = keep_out + margin - math.hypot(x - mx, y - my)
        return x + gap * math.cos(away), y + gap * math.sin(away)
    ux, uy = vx / speed, vy / speed
    along = (x - mx) * ux + (y - my) * uy
    side = (x - mx) * -uy + (y - my) * ux  # > 0: left of the mover's track
    if abs(side) < 1e-6:
        side = -1e-6  # on the track: go to the mover's right
    off = math.copysign(keep_out + margin, side)
    return mx + along * ux - off * uy, my + along * uy + off * ux
