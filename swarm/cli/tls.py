"""`swarm tls`: make the swarm's certificate authority and one TLS directory per host."""

from __future__ import annotations

import argparse


def add_parser(sub: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    t = sub.add_parser(
        "tls",
        help="make the certificates for mutual TLS between hosts (swarm node/router --tls)",
        description="Create a certificate authority for the swarm in DIR (DIR/ca.key: keep it"
        " there, it signs and never travels) and, for each host name, a directory DIR/NAME"
        " holding ca.pem, cert.pem and key.pem (mode 0600): copy DIR/NAME to that host and start"
        " its node or router with --tls DIR/NAME and tls/ endpoints. Every link is then"
        " encrypted, and only holders of a certificate from this CA get one. Run again on the"
        " same DIR to add hosts: the CA is reused, existing hosts are never replaced.",
    )
    t.add_argument("dir", metavar="DIR", help="the swarm's certificate directory")
    t.add_argument(
        "--names",
        required=True,
        metavar="NAME,NAME,...",
        help="host names to issue certificates for, e.g. router,world,auv1,auv2",
    )
    t.add_argument(
        "--days", type=int, default=365, help="validity of new certificates (default 365)"
    )
    t.add_argument(
        "--san",
        action="append",
        default=[],
        metavar="HOST",
        help="an extra address or DNS name to put in every new certificate (repeatable;"
        " recorded only: names are not checked, membership is the CA's signature)",
    )
    t.add_argument("--json", action="store_true", help="print what was written as JSON")
    t.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    import json

    from swarm.cli.common import UserError
    from swarm.ops.certs import CA_KEY_FILE, CertError, make_certs

    try:
        issued = make_certs(args.dir, args.names.split(","), args.days, args.san)
    except (CertError, OSError) as e:
        raise UserError(str(e)) from None
    if args.json:
        print(
            json.dumps({"ca_created": issued.ca_created, "hosts": [str(p) for p in issued.hosts]})
        )
        return 0
    ca = f"{args.dir}/{CA_KEY_FILE}"
    print(f"{'created' if issued.ca_created else 'reused'} the swarm's CA: {ca} (keep it here)")
    for p in issued.hosts:
        print(f"  {p}/  -> copy to host '{p.name}', start it with --tls {p}")
    return 0
