"""The paper's find_dist (Algorithm 1, line 8): free distance along each trajectory.

How far each sampled trajectory can be driven before it comes closer to a
static obstacle than `min_clear` (body radius + static margin), capped at
`d_max`. The path is the rollout over the horizon and then, as in the classic
DWA the paper starts from (a trajectory is the arc of its velocities), the arc
of the sample's end speed and turn rate held on. A sample that ends at rest
drives no further and never reaches an obstacle beyond its rollout: d_max.

The distance is measured along the path, from the start: to the first rollout
step or the first arc point (every half cell) whose clearance is too small.
The paper's clearance term is then (dist - breakDist) / (d_max - breakDist)
(`scoring.distance_to_collision_score`).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from agents.planner.field import ClearanceLookup

Array = NDArray[np.float64]


def free_distance(
    lookup: ClearanceLookup,
    clear: NDArray[np.floating] | None,
    path_len: Array,
    end_x: Array,
    end_y: Array,
    end_phi: Array,
    end_v: Array,
    end_w: Array,
    min_clear: float,
    d_max: float,
    step: float,
) -> Array:
    """Free distance (m) of each of S samples, in [0, d_max].

    `clear` (H, S) is the static clearance at each rollout step (None: all of
    them known to be in open water, every sample then scores d_max) and
    `path_len` (H, S) the distance driven up to each step.
    """
    s_count = end_x.shape[0]
    if clear is None:
        return np.full(s_count, float(d_max))
    blocked = clear < min_clear  # (H, S)
    hit = blocked.any(axis=0)
    first = np.argmax(blocked, axis=0)
    dist = np.where(hit, path_len[first, np.arange(s_count)], d_max)
    todo = np.nonzero(~hit & (end_v > 0.0))[0]
    if todo.size:
        driven = path_len[-1, todo]
        room = d_max - driven  # (T,)
        s = step * np.arange(1, int(np.ceil(d_max / step)) + 1, dtype=float)[:, None]  # (J, 1)
        # A point s along the arc of curvature k lies at the chord s * sinc(k s / 2)
        # in the direction phi + k s / 2 (the straight line when k = 0, no division).
        half = 0.5 * (end_w[todo] / end_v[todo])[None, :] * s  # (J, T)
        chord = s * np.sinc(half / np.pi)
        ang = end_phi[todo][None, :] + half
        px = end_x[todo][None, :] + chord * np.cos(ang)
        py = end_y[todo][None, :] + chord * np.sin(ang)
        ahead = (lookup(px, py) < min_clear) & (s <= room[None, :])
        stop = np.where(ahead.any(axis=0), s[np.argmax(ahead, axis=0), 0], room)
        dist[todo] = driven + stop
    return np.clip(dist, 0.0, d_max)
