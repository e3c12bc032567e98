"""The trajectories of a campaign's traced runs on disk, so a resumed campaign can draw them.

The figures of the paper section need the first seed's trajectories; a
resume that skips those runs must find them where the interrupted campaign
left them. One `.npz` per run under DIR/traces, named by a hash of the run's
key, written atomically before the run's lines go to runs.jsonl: a line in
runs.jsonl for a traced run means its trace file is whole.
"""

from __future__ import annotations

import dataclasses
import hashlib
import io
import json
import zipfile
from pathlib import Path

import numpy as np

from swarm.lab.atomic import atomic_write
from swarm.lab.jobs import Job, run_key
from swarm.mission.trace import Trace

TRACE_DIR = "traces"


def trace_path(out_dir: Path, job: Job) -> Path:
    d = dataclasses.asdict(run_key(job))
    if not d["probe"]:  # the names of traces kept before the probe existed stay valid
        del d["probe"]
    key = json.dumps(d, sort_keys=True)
    return out_dir / TRACE_DIR / f"{hashlib.sha256(key.encode()).hexdigest()[:20]}.npz"


def save_trace(out_dir: Path, job: Job, trace: Trace) -> Path:
    n_obstacles = len(trace.obstacle_xy[0]) if trace.obstacle_xy else 0
    buf = io.BytesIO()
    np.savez(
        buf,
        ids=np.array(trace.ids, dtype=np.int64),
        every=np.array(trace.every),
        t=np.array(trace.t, dtype=np.float64),
        auv_xy=np.array(trace.auv_xy, dtype=np.float64).reshape(len(trace.t), len(trace.ids), 2),
        alive=np.array(trace.alive, dtype=np.bool_).reshape(len(trace.t), len(trace.ids)),
        target_xy=np.array(trace.target_xy, dtype=np.float64).reshape(len(trace.t), 2),
        obstacle_xy=np.array(trace.obstacle_xy, dtype=np.float64).reshape(
            len(trace.t), n_obstacles, 2
        ),
        goals=np.array(json.dumps({str(k): v for k, v in trace.goals.items()})),
    )
    return atomic_write(trace_path(out_dir, job), buf.getvalue())


def load_trace(out_dir: Path, job: Job) -> Trace | None:
    """The run's trace, or None if it has no (whole) file."""
    try:
        with np.load(trace_path(out_dir, job), allow_pickle=False) as z:
            return Trace(
                ids=tuple(int(i) for i in z["ids"]),
                every=int(z["every"]),
                t=[float(x) for x in z["t"]],
                auv_xy=list(z["auv_xy"]),
                alive=list(z["alive"]),
                target_xy=[(float(x), float(y)) for x, y in z["target_xy"]],
                obstacle_xy=list(z["obstacle_xy"]),
                goals={
                    int(k): [tuple(g) for g in v] for k, v in json.loads(str(z["goals"])).items()
                },
            )
    except (OSError, ValueError, KeyError, zipfile.BadZipFile):
        return None
