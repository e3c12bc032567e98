"""The Zenoh bus: the `swarm.net.bus.Bus` interface over Eclipse Zenoh, for one asyncio node.

From a node's view it behaves like `swarm.net.membus`: it publishes bytes on a
key, hands matching publications of *other* nodes to its handlers on the
node's own thread, and consults the same `swarm.net.faults.FaultModel` once per
(message, receiver), on the receive side. Links to and from the world (id 0)
carry sensing and actuation, so only crashes apply to them, exactly as in the
memory bus. Fault delays are in the node's clock units (sim seconds) and are
scheduled on the event loop scaled by the run's speed.

Threads: Zenoh runs subscriber callbacks on its own threads. A callback only
copies the key, the payload and the attachment out of the sample and hands
them to the loop with `call_soon_threadsafe`; it never blocks, never calls
Zenoh, never runs node code. Everything else happens on the loop thread.

Every publication carries an 8-byte attachment, the sender's CLOCK_MONOTONIC
time (shared by all processes of one machine), so the receiver can measure
the latency of state messages between processes.

Liveliness: the node declares a token at `keys.alive(node_id)`; a liveliness
subscriber (with history) keeps the set of live peers and calls `on_peer_lost`
when a peer's token disappears, which on loopback happens milliseconds after
the process dies: far faster than missed heartbeats.
"""

from __future__ import annotations

import asyncio
import contextlib
import json
import struct
import sys
import time
import traceback
from collections import Counter, deque
from collections.abc import Callable, Sequence
from typing import Any

import zenoh

from swarm.net.bus import WORLD_ID, Handler, Keys
from swarm.net.faults import FaultModel
from swarm.net.tls import TlsFiles, check_endpoints
from swarm.net.transport_auth import usrpwd_settings

Clock = Callable[[], float]
PeerCallback = Callable[[int], None]
_STAMP = struct.Struct("<d")
LATENCY_SAMPLES = 2048  # latency samples kept between two reads


BLOCKED_LINK_CLOSE_US = 500_000  # a link that cannot take a message for 0.5 s is dead


def open_session(
    listen: Sequence[str] = (),
    connect: Sequence[str] = (),
    mode: str = "peer",
    multicast: bool = False,
    transport_key: bytes | None = None,
    tls: TlsFiles | None = None,
) -> zenoh.Session:
    """Open a Zenoh session on explicit endpoints.

    Multicast scouting is off by default so that two swarms (or two test runs)
    on one machine never discover each other: a node only talks to the
    endpoints it is given (and what they gossip). With `transport_key` (the
    swarm's key) the session authenticates its transports with the user and
    password derived from it, and accepts only sessions that do the same
    (`swarm.net.transport_auth`). With `tls` every endpoint must be `tls/`:
    links are encrypted and open only between holders of the swarm CA's
    certificates (`swarm.net.tls`). Zenoh's own logging stays off unless
    RUST_LOG asks for it.
    """
    check_endpoints([*listen, *connect], tls is not None)
    zenoh.try_init_log_from_env()
    c = zenoh.Config()
    c.insert_json5("mode", json.dumps(mode))
    c.insert_json5("listen/endpoints", json.dumps(list(listen)))
    c.insert_json5("connect/endpoints", json.dumps([e for e in connect if e not in listen]))
    c.insert_json5("scouting/multicast/enabled", json.dumps(bool(multicast)))
    # Zenoh's own messages (declarations, liveliness) wait this long for a full link
    # queue before the link is closed. With its default of 5 s, a node whose links to a
    # cut-off host expired stopped routing to everyone more often (docs/guide.md,
    # "Several hosts": 4 of 7 runs of a 14 s split, against 1 of 7).
    c.insert_json5(
        "transport/link/tx/queue/congestion_control/block/wait_before_close",
        json.dumps(BLOCKED_LINK_CLOSE_US),
    )
    if tls is not None:
        c.insert_json5("transport/link/protocols", json.dumps(["tls"]))
        c.insert_json5("transport/link/tls", json.dumps(tls.zenoh_settings()))
    if transport_key is None:
        return _open(c, listen, connect, tls is not None)
    with usrpwd_settings(transport_key) as usrpwd:
        c.insert_json5("transport/auth/usrpwd", json.dumps(usrpwd))
        return _open(c, listen, connect, tls is not None)  # Zenoh reads the file here, once


class SessionError(RuntimeError):
    """Zenoh would not open the session (nothing reachable, an endpoint in use): one line."""


def _open(
    c: zenoh.Config, listen: Sequence[str], connect: Sequence[str], tls: bool
) -> zenoh.Session:
    """`zenoh.open`, with its error said in one line that names the endpoints and a likely cause."""
    try:
        return zenoh.open(c)
    except zenoh.ZError as e:
        why = str(e).split(" at /", 1)[0].strip()  # drop the Rust source location
        if "listener" in why.lower():
            hint = "is another process using that port?"
        else:
            hint = "is a router or peer listening there?"
            if tls:
                hint += " With --tls, both ends need certificates from the same swarm CA."
        eps = ", ".join([*listen, *connect]) or "no endpoint"
        raise SessionError(f"cannot open a Zenoh session on {eps}: {why} ({hint})") from None


def src_of(key: str) -> int | None:
    """The publishing node of a key of the swarm's key space, or None (control, unknown)."""
    parts = key.split("/")
    if len(parts) < 4:
        return None
    section = parts[2]
    if section == "world":
        return WORLD_ID
    if section in ("auv", "status"):
        field = parts[3]
    elif section == "raft" and len(parts) >= 5:
        field = parts[4]
    elif section == "ocean" and len(parts) >= 5:
        if parts[3] == "rx":
            return WORLD_ID  # the world delivers what crossed its water
        field = parts[4] if parts[3] == "tx" else ""
    else:
        return None
    return int(field) if field.isdigit() else None


class ZenohBus:
    """One node's view of a Zenoh session (implements swarm.net.bus.Bus)."""

    def __init__(
        self,
        session: zenoh.Session,
        node_id: int,
        loop: asyncio.AbstractEventLoop,
        faults: FaultModel | None = None,
        clock: Clock | None = None,
        speed: float = 1.0,
        keys: Keys | None = None,
        token: bool = True,
    ) -> None:
        self.session = session
        self.node_id = node_id
        self.loop = loop
        self.faults = faults
        self.clock = clock if clock is not None else time.monotonic
        self.speed = speed
        self.keys = keys
        self.stats: Counter[str] = Counter()
        self.peers: set[int] = set()
        self.on_peer_lost: PeerCallback | None = None
        self.on_peer_up: PeerCallback | None = None
        self.after_dispatch: Callable[[], None] | None = None
        self.latency_ms: deque[float] = deque(maxlen=LATENCY_SAMPLES)
        # The same messages' split: (put -> Zenoh's callback here, callback -> handler on
        # the loop), ms; one process clock per machine, so both are true intervals. Messages
        # held back by an injected delay have a latency but no split (the hold is not a hop).
        self.latency_split: deque[tuple[float, float]] = deque(maxlen=LATENCY_SAMPLES)
        self._latency_prefix = f"{keys.root}/auv/" if keys is not None else None
        self._subs: list[Any] = []
        self._pubs: dict[str, Any] = {}
        self._token: Any = None
        self._live_sub: Any = None
        self._closed = False
        self._error_reported = False
        if keys is not None:
            self._live_sub = session.liveliness().declare_subscriber(
                keys.alive("*"), self._on_liveliness_zenoh, history=True
            )
            if token:
                self._token = session.liveliness().declare_token(keys.alive(node_id))

    # --- Bus protocol ----------------------------------------------------------------
    def publish(self, key: str, payload: bytes) -> None:
        if self._closed:
            return
        faults = self.faults
        if faults is not None and not faults.is_up(self.node_id):
            self.stats["dropped_src_down"] += 1
            return
        pub = self._pubs.get(key)
        if pub is None:
            # express: send at once instead of batching; consensus wants every millisecond.
            pub = self._pubs[key] = self.session.declare_publisher(key, express=True)
        pub.put(payload, attachment=_STAMP.pack(time.monotonic()))
        self.stats["published"] += 1

    def subscribe(self, key_expr: str, handler: Handler) -> None:
        """One Zenoh subscriber per call; the hosts never subscribe overlapping expressions,
        so each (message, receiver) gets one fault decision, as on the memory bus."""

        def on_sample(sample: zenoh.Sample) -> None:  # Zenoh thread: copy, hand over, return
            try:
                key = str(sample.key_expr)
                payload = sample.payload.to_bytes()
                att = sample.attachment
                stamp = att.to_bytes() if att is not None else None
                self.loop.call_soon_threadsafe(
                    self._arrive, handler, key, payload, stamp, time.monotonic()
                )
            except Exception:  # noqa: BLE001 - loop closed or a malformed sample: drop it
                pass

        self._subs.append(
            self.session.declare_subscriber(
                key_expr, on_sample, allowed_origin=zenoh.Locality.REMOTE
            )
        )

    # --- loop-thread side ----------------------------------------------------------------
    def _arrive(
        self,
        handler: Handler,
        key: str,
        payload: bytes,
        stamp: bytes | None,
        heard: float | None = None,
    ) -> None:
        """On the loop: a sample Zenoh's thread `heard` (monotonic) for this subscriber."""
        if self._closed:
            return
        self.stats["received"] += 1
        src = src_of(key)
        me = self.node_id
        if src == me:
            self.stats["own"] += 1
            return
        faults = self.faults
        if faults is None or src is None:
            self._dispatch(handler, key, payload, stamp, heard)
            return
        if not faults.is_up(src) or not faults.is_up(me):
            self.stats["dropped_down"] += 1
            return
        if src == WORLD_ID or me == WORLD_ID:
            self._dispatch(handler, key, payload, stamp, heard)
            return
        now = self.clock()
        times = faults.deliveries(src, me, now)
        if not times:
            self.stats["dropped_fault"] += 1
            return
        for t in times:
            delay = (t - now) / self.speed
            if delay <= 0.0:
                self._dispatch(handler, key, payload, stamp, heard)
            else:
                self.loop.call_later(delay, self._deliver_late, handler, key, payload, stamp)

    def _deliver_late(
        self, handler: Handler, key: str, payload: bytes, stamp: bytes | None
    ) -> None:
        if self.faults is not None and not self.faults.is_up(self.node_id):
            self.stats["dropped_down"] += 1
            return
        self._dispatch(handler, key, payload, stamp)

    def _dispatch(
        self,
        handler: Handler,
        key: str,
        payload: bytes,
        stamp: bytes | None,
        heard: float | None = None,
    ) -> None:
        if self._closed:
            return
        if (
            stamp is not None
            and len(stamp) == 8
            and self._latency_prefix is not None
            and key.startswith(self._latency_prefix)
            and key.endswith("/state")
        ):
            now = time.monotonic()
            sent = _STAMP.unpack(stamp)[0]
            lat = (now - sent) * 1000.0
            if 0.0 <= lat < 60_000.0:
                self.latency_ms.append(lat)
                if heard is not None:
                    self.latency_split.append(((heard - sent) * 1000.0, (now - heard) * 1000.0))
        self.stats["delivered"] += 1
        try:
            handler(key, payload)
        except Exception:  # noqa: BLE001 - a node survives anything it is sent
            self.stats["handler_error"] += 1
            if not self._error_reported:
                self._error_reported = True
                print(
                    f"node {self.node_id}: handler error on {key} (counted; further ones silent)",
                    file=sys.stderr,
                )
                traceback.print_exc(file=sys.stderr)
        hook = self.after_dispatch
        if hook is not None:
            hook()

    # --- liveliness ------------------------------------------------------------------
    def _on_liveliness_zenoh(self, sample: zenoh.Sample) -> None:  # Zenoh thread
        try:
            key = str(sample.key_expr)
            alive = sample.kind == zenoh.SampleKind.PUT
            self.loop.call_soon_threadsafe(self._on_liveliness, key, alive)
        except Exception:  # noqa: BLE001 - loop closed: nothing to tell
            pass

    def _on_liveliness(self, key: str, alive: bool) -> None:
        if self._closed:
            return
        last = key.rsplit("/", 1)[-1]
        if not last.isdigit():
            return
        peer = int(last)
        if peer == self.node_id:
            return
        if alive:
            if peer not in self.peers:
                self.peers.add(peer)
                if self.on_peer_up is not None:
                    self.on_peer_up(peer)
            return
        self.peers.discard(peer)
        self.stats["peer_lost"] += 1
        cb = self.on_peer_lost
        if cb is not None:
            try:
                cb(peer)
            except Exception:  # noqa: BLE001 - same rule as message handlers
                self.stats["handler_error"] += 1
                traceback.print_exc(file=sys.stderr)
        hook = self.after_dispatch
        if hook is not None:
            hook()

    # --- reading and closing ---------------------------------------------------------------
    def take_latencies(self) -> list[float]:
        """State-message latencies (ms) measured since the last call."""
        out = list(self.latency_ms)
        self.latency_ms.clear()
        return out

    def take_latency_split(self) -> list[tuple[float, float]]:
        """(Zenoh transit, loop hop) in ms of the state messages since the last call."""
        out = list(self.latency_split)
        self.latency_split.clear()
        return out

    def withdraw_token(self) -> None:
        """Stop announcing this node as alive (peers see it as lost at once)."""
        if self._token is not None:
            with contextlib.suppress(Exception):
                self._token.undeclare()
            self._token = None

    def close(self) -> None:
        """Undeclare everything this bus declared; the caller closes the session."""
        if self._closed:
            return
        self._closed = True
        self.withdraw_token()
        for obj in [*self._subs, *self._pubs.values(), self._live_sub]:
            if obj is None:
                continue
            with contextlib.suppress(Exception):
                obj.undeclare()
        self._subs.clear()
        self._pubs.clear()
