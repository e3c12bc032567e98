"""An outsider on the swarm's switch: a host that can reach every address, with
certificates from another CA and no key. It hears nothing and changes nothing."""

from __future__ import annotations

import json
import sys
from pathlib import Path

from tests.netns_swarm import NETNS_SWARM_MARKS, ROUTER_PORT, NetnsSwarm

pytestmark = NETNS_SWARM_MARKS

# Inside the outsider's namespace: every way in it has, then forged traffic on the swarm's keys.
ATTEMPTS = """
import json, sys, time
from swarm.net.bus import Keys
from swarm.net.tls import TlsFiles
from swarm.net.zenohbus import SessionError, open_session
router, node, own, other, swarm = sys.argv[1:6]
out, heard = {}, []
for name, ep, tls in (
    ("router_tls_other_ca", router, True),
    ("router_tcp", router.replace("tls/", "tcp/"), False),
    ("node_tls_other_ca", node, True),
):
    try:
        s = open_session([], [ep], mode="client", tls=TlsFiles.from_dir(other) if tls else None)
        out[name] = "opened"
        s.close()
    except SessionError:
        out[name] = "refused"
# As a peer it may open (it listens on its own address) but must hear nothing.
peer = open_session([own], [router, node], mode="peer", tls=TlsFiles.from_dir(other))
FORGED = b"forged" * 8
def on_sample(s):
    if bytes(s.payload) != FORGED:  # its own puts come back to its own subscriber
        heard.append(str(s.key_expr))
peer.declare_subscriber("**", on_sample)
root = Keys(swarm).root
for k in range(50):
    for key in ("status/1", "auv/1/state", "raft/1", "world/status", "cmd/1"):
        peer.put(f"{root}/{key}", FORGED)
    time.sleep(0.1)
out["heard"] = heard[:5]
print(json.dumps(out))
peer.close()
"""


def test_an_outsider_on_the_switch_hears_nothing_and_changes_nothing(tmp_path: Path) -> None:
    with NetnsSwarm(tmp_path, outsider=True) as swarm:
        ((leader, term),) = swarm.wait(swarm.settled, 60, "one leader that everyone follows")
        before = {i: len(swarm.statuses(i)) for i in range(1, swarm.n_auvs + 1)}
        router = swarm.routers[0]
        node = f"tls/{swarm.topology.host('auv1').address}:7448"
        other = tmp_path / "other" / "outsider"
        own = f"tls/{swarm.topology.host('outsider').address}:{ROUTER_PORT}"
        done = swarm.hosts.run(
            "outsider",
            [sys.executable, "-c", ATTEMPTS, router, node, own, str(other), swarm.swarm],
            timeout=120,
        )  # fmt: skip
        assert done.returncode == 0, done.stderr[-2000:]
        seen = json.loads(done.stdout.strip().splitlines()[-1])
        after = swarm.settled()
        grew = all(len(swarm.statuses(i)) > before[i] for i in before)
    print(f"outsider: {seen}")
    assert seen["router_tls_other_ca"] == seen["router_tcp"] == "refused"
    assert seen["node_tls_other_ca"] == "refused"
    assert seen["heard"] == []
    assert after == {(leader, term)}  # the same leader in the same term, followed by all
    assert grew  # and the swarm went on talking meanwhile
