"""docker-compose.yml runs what the namespace tests run: two routers, mutual TLS and
transport authentication, every node connected to both routers and to the nodes
before it. No container engine is available here, so the file is held to the
harness's topology by reading it."""

from __future__ import annotations

from pathlib import Path

import yaml

from tests.netns_swarm import NODE_PORT, ROUTER_PORT, NetnsSwarm

REPO = Path(__file__).resolve().parents[1]


def _flags(argv: list[str]) -> dict[str, list[str]]:
    """Each --flag's values (a flag without a value gets ''), in order."""
    out: dict[str, list[str]] = {}
    for k, a in enumerate(argv):
        if a.startswith("--"):
            nxt = argv[k + 1] if k + 1 < len(argv) else ""
            out.setdefault(a, []).append("" if nxt.startswith("--") else nxt)
    return out


def test_the_compose_file_has_the_harness_hosts_with_two_routers_tls_and_authentication(
    tmp_path: Path,
) -> None:
    compose = yaml.safe_load((REPO / "docker-compose.yml").read_text())
    services = compose["services"]
    harness = NetnsSwarm(tmp_path, auvs=5, routers=2)  # the namespace tests' layout
    assert list(services) == harness.topology.names()
    routers = [h.name for h in harness.topology.routers]
    router_eps = {f"tls/{r}:{ROUTER_PORT}" for r in routers}
    for name, svc in services.items():
        flags = _flags(svc["command"])
        assert flags["--tls"] == ["/app/certs/self"], name
        assert f"./certs/{name}:/app/certs/self:ro" in svc["volumes"], name
        assert "--zenoh-auth" in flags, name
        # Every pair is dialled from one end: a router dials the routers before it, a
        # node both routers and the nodes before it, as in the tests.
        if name in routers:
            assert flags["--listen"] == [f"tls/0.0.0.0:{ROUTER_PORT}"], name
            before = routers[: routers.index(name)]
            assert flags.get("--connect", []) == [f"tls/{r}:{ROUTER_PORT}" for r in before], name
            continue
        nodes = [n for n in services if n not in routers]
        before = {f"tls/{n}:{NODE_PORT}" for n in nodes[: nodes.index(name)]}
        assert set(flags["--connect"]) == router_eps | before, name
        assert flags["--listen"] == [f"tls/0.0.0.0:{NODE_PORT}"], name
        assert set(compose["x-node"]["depends_on"]) == set(routers)
        # the harness connects the same node to the same hosts, with the same security
        ours = _flags(harness._node(name) + harness.secure(name))
        by_address = {h.address: h.name for h in harness.topology.hosts}
        hosts = {by_address[ep.split("/")[1].rsplit(":", 1)[0]] for ep in ours["--connect"]}
        assert hosts == {ep.split("/")[1].rsplit(":", 1)[0] for ep in flags["--connect"]}, name
        assert all(ep.startswith("tls/") for ep in ours["--connect"] + ours["--listen"])
        assert {"--tls", "--zenoh-auth"} <= set(ours)
