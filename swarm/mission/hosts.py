"""Hosts: the glue between the pure world/agents and a bus.

`WorldHost` publishes what each AUV senses and takes their commands;
`AuvHost` feeds one `AuvAgent` from the bus and publishes what it returns.
Both are used unchanged by the in-process runner (memory bus, virtual clock)
and by the live nodes (Zenoh bus, wall clock): the only difference between a
simulation and a live run is which bus and which clock they are handed.
"""

from __future__ import annotations

import dataclasses
import sys
import traceback
from collections import Counter
from collections.abc import Callable

from agents.auv import AuvAgent, Outbound
from agents.consensus import ANSWERS, HardState, Heartbeat
from agents.messages import AuvState, Command, Contact, Observation, PlanView
from agents.task import TaskState
from swarm.net.bus import WORLD_ID, Bus, Handler, Keys
from swarm.net.codec import Codec, Received
from world.simulation import Sensed, World

Clock = Callable[[], float]
Persist = Callable[[HardState], None]
MAX_ERRORS_LOGGED = 3  # tracebacks printed per kind of error; the rest are only counted


def observation_of(s: Sensed, tick: int, t: float) -> Observation:
    return Observation(
        tick=tick,
        t=t,
        x=s.x,
        y=s.y,
        phi=s.phi,
        v=s.v,
        w=s.w,
        contacts=tuple(Contact(*c) for c in s.contacts),
        target_fix=s.target_fix,
        failed=s.failed,
        static_hits=s.static_hits,
    )


def claimed_sender(key: str) -> int | None:
    """The sender a peer key names: 'auv/<swarm>/auv/3/state' and 'auv/<swarm>/raft/<to>/3' -> 3.

    None when that segment is not an id as senders write it (str(int)), so no sender
    matches it.
    """
    parts = key.split("/")
    text = parts[3] if parts[2] == "auv" else parts[-1]
    try:
        sender = int(text)
    except ValueError:
        return None
    return sender if str(sender) == text else None


NOT_PEER, PEER, PEER_NAMING_SENDER = "not peer", "peer", "peer naming its sender"


def peer_kind(cls: type) -> str:
    """NOT_PEER: a kind AUVs do not send each other (the world's and viewers');
    PEER_NAMING_SENDER: it names its sender in a `sender` field, which must be the
    envelope's; PEER: any other message of one AUV to another."""
    if issubclass(cls, (Observation, Command, PlanView)):
        return NOT_PEER
    fields = dataclasses.fields(cls) if dataclasses.is_dataclass(cls) else ()
    if hasattr(cls, "sender") or any(f.name == "sender" for f in fields):
        return PEER_NAMING_SENDER
    return PEER


_UNPARSED = object()


class WorldHost:
    """Publishes observations, applies commands; remembers what AUVs report for viewers."""

    def __init__(self, world: World, bus: Bus, codec: Codec, keys: Keys) -> None:
        self.world = world
        self.bus = bus
        self.codec = codec
        self.keys = keys
        self.seq = 0
        self.states: dict[int, AuvState] = {}
        self.plans: dict[int, PlanView] = {}
        self.task: TaskState | None = None  # the newest replicated plan seen on heartbeats
        self.task_stamp: tuple[int, int] = (-1, -1)  # its (term, version)
        self.commands_received: Counter[int] = Counter()
        self.drops: Counter[str] = Counter()
        # Over water the tracker's fix is a transmission (swarm.mission.surface): the fix
        # goes here instead of into the observations.
        self.fix_sink: Callable[[tuple[float, float, float] | None], None] | None = None
        bus.subscribe(keys.cmd("*"), self._on_cmd)
        bus.subscribe(keys.state("*"), self._on_state)
        bus.subscribe(keys.plan("*"), self._on_plan)
        bus.subscribe(keys.raft("all", "*"), self._on_broadcast)

    def publish_observations(self) -> None:
        w = self.world
        for s in w.sense():
            if s.failed:
                continue  # a failed vehicle's computer no longer listens
            self.seq += 1
            msg = observation_of(s, w.tick, w.t)
            if self.fix_sink is not None:
                self.fix_sink(msg.target_fix)
                msg = dataclasses.replace(msg, target_fix=None)
            self.bus.publish(self.keys.obs(s.auv_id), self.codec.encode(msg, WORLD_ID, self.seq))

    def _decode(self, key: str, payload: bytes, cls: type) -> tuple[int, object] | None:
        r = self.codec.decode(payload)
        if r is None:
            return None
        if not isinstance(r.msg, cls) or key.split("/")[3] != str(r.sender):
            self.drops["mismatched"] += 1
            return None
        return r.sender, r.msg

    def _on_cmd(self, key: str, payload: bytes) -> None:
        got = self._decode(key, payload, Command)
        if got is None:
            return
        sender, msg = got
        assert isinstance(msg, Command)
        self.commands_received[sender] += 1
        self.world.set_command(sender, msg.v, msg.w)

    def _on_state(self, key: str, payload: bytes) -> None:
        got = self._decode(key, payload, AuvState)
        if got is not None:
            self.states[got[0]] = got[1]  # type: ignore[assignment]

    def _on_plan(self, key: str, payload: bytes) -> None:
        got = self._decode(key, payload, PlanView)
        if got is not None:
            self.plans[got[0]] = got[1]  # type: ignore[assignment]

    def _on_broadcast(self, key: str, payload: bytes) -> None:
        """Heartbeats carry the leader's task state; the world keeps it for viewers."""
        r = self.codec.decode(payload)
        if r is None or not isinstance(r.msg, Heartbeat) or r.msg.task is None:
            return
        stamp = (r.msg.task_term, r.msg.task_version)
        if stamp > self.task_stamp:
            self.task_stamp = stamp
            self.task = r.msg.task

    @property
    def dropped(self) -> dict[str, int]:
        return dict(self.codec.dropped + self.drops)


def _is_answer(o: Outbound) -> bool:
    """A consensus answer: a promise the receiver counts (see `AuvHost`)."""
    return o.channel == "raft" and isinstance(o.msg, ANSWERS)


class AuvHost:
    """Runs one agent on a bus: decode, dispatch with `now`, persist, encode and publish.

    With `persist` (the live node's state file) the consensus node's hard state
    is handed to it whenever it changed, before any answer of the same call is
    published: a vote, a pre-vote or an acknowledgement is a promise that other
    nodes count, so it leaves only once the state it promises is on disk (a
    vote that is not on disk must not be cast). Requests and heartbeats go out
    first and the write overlaps their flight, as etcd's raft allows with
    asynchronous storage writes: they promise nothing, and what this node
    counts for itself (its own vote, its own copy of the task) is only counted
    when the answers come back, on a later call, after the write. If persisting
    fails, the answers are not sent, and if requests or heartbeats already went
    out, the consensus node steps down as after a restart, so that a state
    that is not on disk is never counted. A message that cannot be encoded is
    counted and logged, and the others still go out.
    """

    def __init__(
        self,
        agent: AuvAgent,
        bus: Bus,
        codec: Codec,
        keys: Keys,
        clock: Clock,
        persist: Persist | None = None,
    ) -> None:
        self.agent = agent
        self.id = agent.id
        self.bus = bus
        self.codec = codec
        self.keys = keys
        self.clock = clock
        self.seq = 0
        self.drops: Counter[str] = Counter()
        self.sent: Counter[str] = Counter()
        self.sent_bytes: Counter[str] = Counter()  # encoded bytes per channel, as offered
        self._keys = {
            "cmd": keys.cmd(self.id),
            "state": keys.state(self.id),
            "plan": keys.plan(self.id),
            "raft": keys.raft("all", self.id),
        }
        self._claimed: dict[str, int | None] = {}  # key -> the sender id it names
        self._peer_kinds = {cls: peer_kind(cls) for cls in codec.kinds.values()}
        self.persist = persist
        self._persisted = agent.raft.hard_stamp  # what the store holds (restored or fresh)
        self.errors: Counter[str] = Counter()
        bus.subscribe(keys.obs(self.id), self._on_obs)
        self._subscribe_peers()

    def _subscribe_peers(self) -> None:
        """What this AUV hears from the others: their states and consensus messages."""
        bus, keys = self.bus, self.keys
        bus.subscribe(keys.state("*"), self._on_peer_msg)
        bus.subscribe(keys.raft(self.id, "*"), self._on_peer_msg)
        bus.subscribe(keys.raft("all", "*"), self._on_peer_msg)

    @property
    def next_due(self) -> float:
        """When `on_timer` next has something to do (the agent's timers)."""
        return self.agent.next_timer_at

    def _on_obs(self, key: str, payload: bytes) -> None:
        r = self.codec.decode(payload)
        if r is None:
            return
        if r.sender != WORLD_ID or not isinstance(r.msg, Observation):
            self.drops["mismatched"] += 1
            return
        self.send(self.agent.on_observation(r.msg, self.clock()))

    def _on_peer_msg(self, key: str, payload: bytes) -> None:
        r = self.codec.decode(payload)
        if r is None:
            return
        sender = r.sender
        if sender == self.id:
            return  # our own, back from the transport
        if self._mismatched(key, r):
            self.drops["mismatched"] += 1
            return
        outs = self.agent.on_message(sender, r.msg, self.clock())
        if outs or self.persist is not None:  # a neighbour's state answers nothing
            self.send(outs)

    def _mismatched(self, key: str, r: Received) -> bool:
        """Whether a peer message is not what its key claims: another sender than the
        key names, a kind AUVs do not send each other, or a body naming another sender."""
        claimed = self._claimed.get(key, _UNPARSED)
        if claimed is _UNPARSED:
            claimed = self._claimed[key] = claimed_sender(key)
        msg = r.msg
        kind = self._peer_kinds.get(type(msg), NOT_PEER)
        return (
            claimed != r.sender
            or kind == NOT_PEER
            or (kind == PEER_NAMING_SENDER and msg.sender != r.sender)
        )

    @staticmethod
    def peer_msg_to_many(key: str, payload: bytes, handlers: list[Handler]) -> None:
        """What each handler, an `AuvHost._on_peer_msg`, would do with this delivery, in
        order: a fan-out for the memory hub (`MemoryHub.add_fan_out`).

        The decode and the checks of key, sender and kind do not depend on the
        receiver when the hosts' codecs are plain ones sharing a decode cache (the
        in-process runner's): they are made once, and each host only counts what it
        drops or hands the message to its agent. Anything else (authenticating
        codecs, which keep per-sender state) goes through the handlers one by one.
        """
        hosts: list[AuvHost] = [h.__self__ for h in handlers]  # type: ignore[attr-defined]
        codec = hosts[0].codec
        cache = codec.cache if type(codec) is Codec else None
        if (
            cache is None
            or type(payload) is not bytes
            or any(type(h.codec) is not Codec or h.codec.cache is not cache for h in hosts)
        ):
            for handler in handlers:
                handler(key, payload)
            return
        reason, r = cache.get(payload) or cache.put(payload, codec.decode_uncounted(payload))
        if r is None:
            for host in hosts:
                host.codec.dropped[reason] += 1  # type: ignore[index]
            return
        sender, msg = r.sender, r.msg
        mismatched = hosts[0]._mismatched(key, r)
        for host in hosts:
            if sender == host.id:
                continue  # our own, back from the transport
            if mismatched:
                host.drops["mismatched"] += 1
                continue
            outs = host.agent.on_message(sender, msg, host.clock())
            if outs or host.persist is not None:
                host.send(outs)

    def on_timer(self) -> None:
        self.send(self.agent.on_timer(self.clock()))

    def on_peer_joined(self, peer: int) -> None:
        self.agent.on_peer_joined(peer, self.clock())

    def on_peer_lost(self, peer: int) -> None:
        self.send(self.agent.on_peer_lost(peer, self.clock()))

    def send(self, outs: list[Outbound]) -> None:
        if not outs and self.persist is None:
            return  # most deliveries (a neighbour's state) answer nothing
        changed = self.persist is not None and self.agent.raft.hard_stamp != self._persisted
        if not changed:
            self._publish(outs)
            return
        answers = [o for o in outs if _is_answer(o)]
        first = [o for o in outs if not _is_answer(o)]
        self._publish(first)
        if self._persist():
            self._publish(answers)
        elif any(o.channel == "raft" for o in first):
            # A request or heartbeat of a state that is not on disk is out: stand down
            # (a follower again, refusing votes for a while) so that no answer to it
            # can ever make this node count that state.
            raft = self.agent.raft
            raft.crash()
            raft.restart(self.clock())

    def _publish(self, outs: list[Outbound]) -> None:
        keys = self._keys
        for o in outs:
            self.seq += 1
            key = keys.get(o.channel)
            if key is None or o.channel == "raft":
                key = keys["raft"] if o.to is None else self.keys.raft(o.to, self.id)
            try:
                payload = self.codec.encode(o.msg, self.id, self.seq)
            except (ValueError, TypeError, OverflowError):
                self._error("encode_error", f"cannot encode {type(o.msg).__name__}")
                continue
            self.sent[o.channel] += 1
            self.sent_bytes[o.channel] += len(payload)
            self.bus.publish(key, payload)

    def _persist(self) -> bool:
        raft = self.agent.raft
        stamp = raft.hard_stamp
        try:
            self.persist(raft.hard_state)  # type: ignore[misc]
        except (OSError, ValueError, TypeError):
            self._error("persist_error", "cannot save the Raft state; not sending its messages")
            return False
        self._persisted = stamp
        return True

    def _error(self, kind: str, text: str) -> None:
        """Count an error of this host; log the first few with their traceback."""
        self.errors[kind] += 1
        if self.errors[kind] <= MAX_ERRORS_LOGGED:
            print(f"AUV{self.id}: {text} ({kind} #{self.errors[kind]}):", file=sys.stderr)
            traceback.print_exc(file=sys.stderr)

    @property
    def dropped(self) -> dict[str, int]:
        """Everything dropped or refused, by reason: decoding, routing, consensus, errors."""
        rejected = Counter({f"raft_{k}": v for k, v in self.agent.raft.rejected.items()})
        return dict(self.codec.dropped + self.drops + rejected + self.errors)
