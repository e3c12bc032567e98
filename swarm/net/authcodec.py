"""The codec of an authenticated swarm: seal what is encoded, verify and police what is decoded.

`AuthenticatedCodec` wraps the plain `Codec` and keeps its interface
(`encode`, `decode`, `dropped`), so a host or node does not know which it has.
Decoding checks, in this order, each drop counted under its reason:

0. `oversized`: larger than any envelope, refused before it is hashed;
1. `bad_tag`: the HMAC does not verify under the swarm's key (`swarm.net.auth`);
2. everything the plain codec checks (malformed, foreign, invalid, ...);
3. `replayed`: this receiver has seen that sender's (boot, counter), or it is
   older than the sender's window or from an earlier run of it;
4. `unauthorised`: the sender may not send that kind (`swarm.net.policy`).
"""

from __future__ import annotations

from collections.abc import Iterable
from typing import Any

from swarm.net.auth import OVERHEAD, SwarmAuth
from swarm.net.codec import MAX_PAYLOAD_BYTES, Codec, DecodeCache, Received
from swarm.net.policy import may_send


class AuthenticatedCodec:
    """A `Codec` whose envelopes carry a tag, checked on the way in."""

    def __init__(
        self,
        swarm: str,
        auth: SwarmAuth,
        message_types: Iterable[type] | None = None,
        cache: DecodeCache | None = None,
    ) -> None:
        self.plain = Codec(swarm, message_types, cache)
        self.swarm = swarm
        self.kinds = self.plain.kinds
        self.dropped = self.plain.dropped  # one set of counters for both layers
        self._sealer = auth.sealer
        self._verifier = auth.verifier()

    def encode(self, msg: Any, sender: int, seq: int) -> bytes:
        return self._sealer.seal(self.plain.encode(msg, sender, seq))

    def decode(self, data: bytes) -> Received | None:
        if len(data) > MAX_PAYLOAD_BYTES + OVERHEAD:  # before spending a hash on it
            self.dropped["oversized"] += 1
            return None
        opened = self._verifier.open(data)
        if opened is None:
            self.dropped["bad_tag"] += 1
            return None
        envelope, boot, counter = opened
        r = self.plain.decode(envelope)
        if r is None:
            return None
        if not self._verifier.fresh(r.sender, boot, counter):
            self.dropped["replayed"] += 1
            return None
        if not may_send(r.sender, r.kind):
            self.dropped["unauthorised"] += 1
            return None
        return r

    @property
    def dropped_total(self) -> int:
        return sum(self.dropped.values())


def make_codec(
    swarm: str,
    auth: SwarmAuth | None = None,
    message_types: Iterable[type] | None = None,
    cache: DecodeCache | None = None,
) -> Codec | AuthenticatedCodec:
    """The swarm's codec: authenticated when there is a key."""
    if auth is None:
        return Codec(swarm, message_types, cache)
    return AuthenticatedCodec(swarm, auth, message_types, cache)
