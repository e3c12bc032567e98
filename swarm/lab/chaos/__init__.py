"""`swarm chaos`: random fault schedules against the consensus layer alone, on a virtual clock.

Five sans-IO `RaftNode`s run each random fault schedule as a discrete-event
simulation, and Raft's safety and liveness invariants are checked after every
event. One job per module:
- `schedules`: `ChaosConfig`, the random `ChaosSchedule`s and the post-heal bound;
- `cluster`: `simulate`, one schedule's event loop (delivery through the
  `FaultModel`, crashes and restarts, liveliness hints, proposals);
- `invariants`: the checks the cluster runs after every event, and the
  failover and split-vote bookkeeping;
- `report`: `run_chaos` over many schedules, and its human summary;
- `acoustic`: the TDMA channel of `--timings acoustic` (frames, flight, loss).
"""

from __future__ import annotations

from swarm.lab.chaos.acoustic import AcousticChannel, FrameRecord, Outbox, unet_channel
from swarm.lab.chaos.cluster import ScheduleOutcome, simulate
from swarm.lab.chaos.report import format_chaos_report, run_chaos
from swarm.lab.chaos.schedules import (
    ChaosConfig,
    ChaosSchedule,
    acoustic_config,
    heal_bound,
    random_schedule,
)

__all__ = [
    "AcousticChannel",
    "ChaosConfig",
    "ChaosSchedule",
    "FrameRecord",
    "Outbox",
    "ScheduleOutcome",
    "acoustic_config",
    "format_chaos_report",
    "heal_bound",
    "random_schedule",
    "run_chaos",
    "simulate",
    "unet_channel",
]
