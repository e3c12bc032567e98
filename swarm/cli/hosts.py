"""`swarm hosts`: hosts in network namespaces on this machine, for multi-host runs (root).

swarm hosts up --auvs 5 --routers 2     # make them; prints each host's namespace and address
ip netns exec swn-TAG-auv1 swarm node auv --id 1 ... --connect tcp/ROUTER:7447
swarm hosts cut TAG auv1                # a real partition: auv1's switch port goes down
swarm hosts rejoin TAG auv1
swarm hosts list
swarm hosts down TAG                    # or --all: stops what runs in them, deletes them
"""

from __future__ import annotations

import argparse
import json


def add_parser(sub: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    ho = sub.add_parser(
        "hosts",
        help="hosts in network namespaces, joined by a switch of their own (root)",
        description=__doc__,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    hs = ho.add_subparsers(dest="hosts_command", metavar="ACTION", required=True)
    up = hs.add_parser("up", help="make a switch and one namespace per host; they stay until down")
    up.add_argument("--auvs", type=int, default=5, help="AUV hosts auv1..auvN (default 5)")
    up.add_argument("--routers", type=int, default=1, help="router hosts (default 1)")
    up.add_argument("--no-world", action="store_true", help="no world host")
    up.add_argument("--outsider", action="store_true", help="also a host outside the swarm")
    up.add_argument("--tag", default=None, help="6 hex digits naming the swarm (default: random)")
    up.add_argument("--json", action="store_true", help="print the topology as JSON")
    down = hs.add_parser("down", help="stop what runs in a swarm's hosts and delete them")
    down.add_argument("tag", nargs="?", default=None, help="the swarm's tag (see list)")
    down.add_argument("--all", action="store_true", help="every swarm this project made")
    ls = hs.add_parser("list", help="the namespace swarms on this machine")
    ls.add_argument("--json", action="store_true", help="as JSON")
    for name, what in (("cut", "take a host's link down"), ("rejoin", "bring it back up")):
        c = hs.add_parser(name, help=what)
        c.add_argument("tag", help="the swarm's tag")
        c.add_argument("host", help="the host, e.g. auv1 or router2")
    ho.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from swarm.cli.common import UserError
    from swarm.netns import harness
    from swarm.netns.topology import check_tag, make_topology, new_tag

    why = harness.unavailable()
    if why is not None:
        raise UserError(why)
    action = args.hosts_command
    try:
        if action == "up":
            tag = check_tag(args.tag) if args.tag else new_tag()
            if any(s["tag"] == tag for s in harness.swarms()):
                raise UserError(f"a swarm with tag {tag} exists: swarm hosts down {tag}")
            topo = make_topology(tag, args.routers, args.auvs, not args.no_world, args.outsider)
            harness.Hosts(topo, held=True).up()
            if args.json:
                print(json.dumps(topo.to_json(), indent=2))
            else:
                print(f"swarm {tag}: switch {topo.switch}")
                for h in topo.hosts:
                    print(f"  {h.name:<9} {h.address:<15} ip netns exec {h.netns} ...")
                print(f"remove with: swarm hosts down {tag}")
            return 0
        if action == "down":
            if args.all == (args.tag is not None):
                raise UserError("name one swarm's tag, or --all")
            tags = [s["tag"] for s in harness.swarms()] if args.all else [check_tag(args.tag)]
            for tag in tags:
                gone = harness.remove(tag)
                print(f"swarm {tag}: removed {len(gone)} namespaces")
            return 0
        if action == "list":
            found = harness.swarms()
            if args.json:
                print(json.dumps(found, indent=2))
            elif not found:
                print("no namespace swarms")
            for s in [] if args.json else found:
                owner = "held until down" if s["owner"] is None else f"owner pid {s['owner']}"
                state = "" if s["owner_alive"] else " (owner gone: the next up removes it)"
                print(f"swarm {s['tag']}: {len(s['namespaces'])} namespaces, {owner}{state}")
            return 0
        hosts = harness.held(check_tag(args.tag))
        (hosts.cut if action == "cut" else hosts.rejoin)(args.host)
        print(f"swarm {args.tag}: {args.host} {'cut off' if action == 'cut' else 'rejoined'}")
        return 0
    except KeyError as e:
        raise UserError(str(e.args[0])) from None
    except (ValueError, harness.NetnsError) as e:
        raise UserError(str(e)) from None
