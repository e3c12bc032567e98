"""The launch plan, pure: the endpoints, and each child's name, node id, argv and log file.

A launch is the world and one process per AUV (`python -m swarm.cli node ...`),
wired as a full mesh of explicit Zenoh endpoints in peer mode (no router, no
multicast: two swarms never meet): every process, the launcher included,
listens on its own loopback endpoint and connects to those before it (the
launcher, the world, then the AUVs in order). Every pair is linked and dialled
from one end only: Zenoh redials what it dialled, so a restarted node is
dialled again by those after it, and a pair that both dial each other can be
left, after a stall longer than the link lease, with a link on which neither
hears the other (zenoh issue 2806; tests/test_netns_split.py).

Nothing here starts a process or opens a socket: the plan is computed from the
options, the loaded scenario, the ports chosen and the log directory. The argv
of a child is what follows `python -m swarm.cli`; the supervisor adds what
depends on the run itself (the lifetime pipe's `--parent-fd`, `--restarted`).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from swarm.live.raft_store import state_file_path
from swarm.mission.scenario import LoadedScenario
from swarm.ops.options import LaunchOptions


def endpoint(port: int) -> str:
    return f"tcp/127.0.0.1:{port}"


@dataclass(frozen=True)
class ChildPlan:
    """One node process to start."""

    name: str  # "world" | "auv3"
    node: int  # 0 for the world
    argv: tuple[str, ...]  # after `python -m swarm.cli`
    log: Path  # its stderr (and the world's stdout) go here


@dataclass(frozen=True)
class LaunchPlan:
    """Where every process listens and what to start, the world first."""

    endpoints: dict[str, str]  # "launcher", "world"
    auv_endpoints: dict[int, str]  # AUV id -> its endpoint
    children: tuple[ChildPlan, ...]  # the world, then the AUVs in scenario order
    result_file: Path  # where the world writes the mission's result


def key_file_path(logdir: Path) -> Path:
    """The swarm's key, in its run directory (0700), readable by its owner only."""
    return logdir / "swarm.key"


def plan_launch(
    opts: LaunchOptions,
    loaded: LoadedScenario,
    *,
    swarm: str,
    rerun: str,
    ports: list[int],
    logdir: Path,
) -> LaunchPlan:
    """The plan of a launch; `ports`: the launcher's, the world's, then one per AUV."""
    ids = [a.id for a in loaded.config.auvs]
    eps = {"launcher": endpoint(ports[0]), "world": endpoint(ports[1])}
    auv_eps = {a: endpoint(p) for a, p in zip(ids, ports[2:], strict=True)}
    every = [eps["launcher"], eps["world"], *auv_eps.values()]
    common = _common_argv(opts, loaded.path, swarm)
    common += ["--key-file", str(key_file_path(logdir))]
    result_file = logdir / "result.json"

    def connects(own: str) -> list[str]:
        return [x for e in every[: every.index(own)] for x in ("--connect", e)]

    world = ["node", "world", *common, "--listen", eps["world"], *connects(eps["world"])]
    world += ["--rerun", rerun, "--result-file", str(result_file)]
    if opts.duration is not None:
        world += ["--duration", repr(float(opts.duration))]
    if opts.keep_running:
        world += ["--keep-running"]
    children = [ChildPlan("world", 0, tuple(world), logdir / "world.log")]
    for aid in ids:
        ep = auv_eps[aid]
        argv = ["node", "auv", "--id", str(aid), *common, "--listen", ep, *connects(ep)]
        argv += ["--raft-state", opts.raft_state]
        argv += ["--state-file", str(state_file_path(logdir, aid))]
        if rerun != "off":
            argv += ["--plans"]
        children.append(ChildPlan(f"auv{aid}", aid, tuple(argv), logdir / f"auv{aid}.log"))
    return LaunchPlan(eps, auv_eps, tuple(children), result_file)


def _common_argv(opts: LaunchOptions, scenario: str, swarm: str) -> list[str]:
    """The flags the world and every AUV share: scenario, swarm, speed, faults, overrides."""
    a = opts
    out = [scenario, "--swarm", swarm, "--speed", repr(float(a.speed))]
    if a.seed is not None:
        out += ["--seed", str(a.seed)]
    if a.method is not None:
        out += ["--method", a.method]
    for opt, v in (("--latency", a.latency), ("--jitter", a.jitter), ("--loss", a.loss)):
        if v is not None:
            out += [opt, repr(float(v))]
    if a.partition:
        out += ["--partition", a.partition]
    for item in a.overrides:
        out += ["--set", item]
    return out
