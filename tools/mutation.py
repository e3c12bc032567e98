"""Mutation testing of the paths that keep the swarm safe, with mutmut: one command for all.

    python tools/mutation.py                     # every target; rewrites tests/mutation/REPORT.md
    python tools/mutation.py consensus auth      # some targets (the report is printed only)
    python tools/mutation.py --max-children 2    # worker processes (default: all cores)

mutmut (configured in pyproject.toml, [tool.mutmut]) copies the packages into mutants/,
makes one-line regressions (operators swapped, constants moved, conditions negated,
statements dropped, arguments removed) in the functions listed below, and runs against
each mutant the fast tests that reached its function when unmutated. A mutant no test
kills either gets a test or is explained in EQUIVALENT below with why it cannot change
behaviour; the command fails while any other mutant survives, or reaches no test.

The targets are the safety-relevant functions of each module, not every function in it:
the consensus rules on votes, terms, bars, leases and validation (not the liveness
additions: hint ranks, retries, round trips), the state file's layout and syncs, the
authentication and who may send what, the codec's checks, the DWA's admissibility (the
decision, the open-water shortcut and the mover pre-filter; not yet the braking probe, the
evasion fallback or the float32 buffers of the gap computation) and critics, and the
mission's outcome. String mutations are off: the strings in these
functions are diagnostics and counter names (the counters are asserted by the tests).
"""

from __future__ import annotations

import argparse
import fnmatch
import json
import os
import subprocess
import sys
import time
from dataclasses import dataclass
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
REPORT = REPO / "tests" / "mutation" / "REPORT.md"


@dataclass(frozen=True)
class Target:
    """One safety path: its source files, the functions mutated in them, and what covers them."""

    files: tuple[str, ...]
    functions: tuple[str, ...]  # mutmut's mangled names, fnmatch patterns
    tests: str  # the fast tests that cover it (mutmut picks, per function, those that reach it)


def _methods(module: str, cls: str, *names: str) -> tuple[str, ...]:
    return tuple(f"{module}.x\u01c1{cls}\u01c1{n}" for n in names)


def _functions(module: str, *names: str) -> tuple[str, ...]:
    return tuple(f"{module}.x_{n}" for n in names)


NODE = "agents.consensus.node"
TARGETS: dict[str, Target] = {
    # The voting rules: who grants what, in which term, and the bars and leases that stop it.
    "consensus": Target(
        ("agents/consensus/node.py",),
        _methods(
            NODE,
            "RaftNode",
            "restart",
            "_ready",
            "_become_follower",
            "_in_lease",
            "_up_to_date",
            "_on_prevote_request",
            "_on_prevote_response",
            "_on_vote_request",
            "_on_vote_response",
        )
        + _functions(NODE, "_invalid"),
        "tests/test_consensus_*.py",
    ),
    # The roles: campaigns, leadership, CheckQuorum, the register, the entry points.
    "consensus_roles": Target(
        ("agents/consensus/node.py",),
        _methods(
            NODE,
            "RaftNode",
            "__init__",
            "tick",
            "receive",
            "_become_candidate",
            "_become_leader",
            "_quorum_acked",
            "_take_task",
        ),
        "tests/test_consensus_*.py",
    ),
    "raft_store": Target(
        ("swarm/live/raft_store.py", "swarm/live/auv_node.py"),
        _methods("swarm.live.raft_store", "RaftStore", "load", "save", "_read_slots", "_rewrite")
        + _functions("swarm.live.raft_store", "_slot_bytes")
        + _methods("swarm.live.auv_node", "AuvNode", "_restore"),
        "tests/test_raft_store.py, tests/test_raft_store_sync.py",
    ),
    "auth": Target(
        ("swarm/net/authcodec.py", "swarm/net/policy.py", "swarm/net/auth.py"),
        _methods("swarm.net.authcodec", "AuthenticatedCodec", "encode", "decode")
        + _functions("swarm.net.policy", "may_send")
        + _methods("swarm.net.auth", "Verifier", "open", "fresh")
        + _methods("swarm.net.auth", "Sealer", "seal")
        + _functions("swarm.net.auth", "read_key", "parse_key"),
        "tests/test_auth.py, tests/test_policy_matrix.py",
    ),
    "codec": Target(
        ("swarm/net/codec.py", "swarm/net/wirecode.py"),
        _methods("swarm.net.codec", "Codec", "encode", "decode", "decode_uncounted")
        + _functions(
            "swarm.net.wirecode",
            "_scalar_check",
            "_decode_parts",
            "_encode_value",
            "_fixed_converters",
            "_sequence_converters",
        ),
        "tests/test_codec.py, tests/test_wirecode.py",
    ),
    "dwa": Target(
        ("agents/planner/dwa.py", "agents/planner/critics.py"),
        _methods("agents.planner.dwa", "DwaCore", "_admissibility", "_near_movers")
        + _methods("agents.planner.dwa", "MovingSet", "near_mask")
        + tuple(f"agents.planner.critics.x\u01c1*\u01c1{n}" for n in ("score", "prepare")),
        "tests/test_planner_{core,critics,limits,movers}.py",
    ),
    "outcome": Target(
        ("world/metrics.py", "swarm/mission/supervisor.py"),
        _functions("world.metrics", "encircled", "angular_gaps")
        + _methods("world.metrics", "EncirclementTracker", "update")
        + _functions("swarm.mission.supervisor", "outcome_of"),
        "tests/test_world_metrics.py, tests/test_capture.py",
    ),
}

# Mutants that survive because they cannot change behaviour: mutant name -> why. A name is
# tied to its function's source: if that function changes, mutmut renumbers its mutants,
# a stale entry no longer matches, and the survivor shows up unexplained (the safe side).
_FRESH_DEAD = "restart arms the election before it returns, and `_fresh` is read only by a node not yet armed, which only __init__ leaves it: after a restart it is never read"
_TRUTHY = "`{}` is private and only ever tested for truth: None and False read alike"
_SPAN_DEAD = "`_bar_span` is read only by a node not yet armed, and this block arms it; restart arms before it returns, so the span is never read again"
_RS = "swarm.live.raft_store.x\u01c1RaftStore\u01c1"
_COUNTS = "the drop counts of the store's private codec are never read: only their keys, to name the reasons in the error"
_SEQ = "only the order of the two slots' sequence numbers is ever compared, and it is kept"
_FRESH = "swarm.net.auth.x\u01c1Verifier\u01c1fresh__mutmut_"
_BITS = "bits at or beyond WINDOW are never read: a counter that far back is refused by `back >= WINDOW` first"
_ADM = "agents.planner.dwa.x\u01c1DwaCore\u01c1_admissibility__mutmut_"
_DTYPE = "the positions are floats wherever they come from (the world's arrays, float tuples); numpy's float operations give the same values for an int array"
_MSGPACK = "the argument is msgpack's own default in every version the project allows (msgpack>=1.0), so leaving it out changes nothing"
_STRICTER = "a stricter inline check only sends more values to the plain decoder, which gives the same result (tests/test_wirecode.py holds the two equal, refusals included): only slower"
_OPT_CONVERTED = "an optional scalar part then takes a converter, the inner scalar's plain one, instead of the inline check: the same values, more slowly"
_OPT_NONE = "the check of an optional part becomes `a is None or None`: None still passes as None, and anything else fails it and goes to the plain decoder, which gives the same result"
_OPT_PART = "an optional part that is not a scalar then takes the optional type's own converter, which maps None to None and decodes anything else as the inner type's converter does: the same values"
_ZIP = "the fields and the decoded values are always of one length (one value per field, built from the fields), so zip's strictness is never tested"
_BOUND = "differs only for a gap equal to the float bound itself, which is a tolerance (1e-12) put there to absorb rounding: not a value a formation's angles produce"
EQUIVALENT: dict[str, str] = {
    # consensus
    f"{NODE}.x\u01c1RaftNode\u01c1restart__mutmut_3": "restart arms the timers, so no read of `_now` comes before the next call sets it: the only reads outside a call are a leader's (has_quorum, lease_expiry, heartbeats), and a restarted node is a follower with no leader",
    f"{NODE}.x\u01c1RaftNode\u01c1_ready__mutmut_7": "a bar of zero span ends at the call that sets it: votes are refused only while now < barred_until, and a deadline is at least now",
    f"{NODE}.x\u01c1RaftNode\u01c1_ready__mutmut_11": _SPAN_DEAD,
    f"{NODE}.x\u01c1RaftNode\u01c1_ready__mutmut_12": _SPAN_DEAD,
    f"{NODE}.x\u01c1RaftNode\u01c1_ready__mutmut_22": _FRESH_DEAD.replace(
        "restart arms", "this block arms"
    ),
    f"{NODE}.x\u01c1RaftNode\u01c1_ready__mutmut_23": _FRESH_DEAD.replace(
        "restart arms", "this block arms"
    ),
    f"{NODE}.x\u01c1RaftNode\u01c1_become_follower__mutmut_7": _TRUTHY.format("_poll_won"),
    f"{NODE}.x\u01c1RaftNode\u01c1_become_follower__mutmut_9": "the one caller that passes a leader, the heartbeat handler, sets `_leader_id` to that same sender right after; every other caller passes None",
    f"{NODE}.x\u01c1RaftNode\u01c1_become_follower__mutmut_11": "a follower's refusals are never read: every reader is a (pre-)candidate, and a campaign sets them anew before it asks",
    f"{NODE}.x\u01c1RaftNode\u01c1_become_candidate__mutmut_9": _TRUTHY.format("_poll_won"),
    f"{NODE}.x\u01c1RaftNode\u01c1_become_candidate__mutmut_11": _TRUTHY.format("_hinted"),
    f"{NODE}.x\u01c1RaftNode\u01c1_become_leader__mutmut_4": _TRUTHY.format("_poll_won"),
    f"{NODE}.x\u01c1RaftNode\u01c1_become_leader__mutmut_6": _TRUTHY.format("_hinted"),
    f"{NODE}.x\u01c1RaftNode\u01c1_become_leader__mutmut_5": "a leader never reads `_poll_won` (tick and next_deadline take the leader's branch first), and every way out of leadership goes through _become_follower, which clears it",
    f"{NODE}.x\u01c1RaftNode\u01c1_take_task__mutmut_3": "one stamp names one value (only the leader of task_term writes stamps of that term, and it bumps the version on every write), so a heartbeat of the stamp already held brings the value already held",
    f"{NODE}.x\u01c1RaftNode\u01c1restart__mutmut_4": _FRESH_DEAD,
    f"{NODE}.x\u01c1RaftNode\u01c1restart__mutmut_5": _FRESH_DEAD,
    f"{NODE}.x\u01c1RaftNode\u01c1_on_prevote_request__mutmut_10": _TRUTHY.format("_poll_won"),
    f"{NODE}.x\u01c1RaftNode\u01c1_on_prevote_request__mutmut_20": "a message whose sender is the node itself never reaches a handler (`receive` drops it), so sender == own id cannot occur here",
    f"{NODE}.x\u01c1RaftNode\u01c1_on_prevote_request__mutmut_23": _TRUTHY.format("_poll_won"),
    f"{NODE}.x\u01c1RaftNode\u01c1_on_prevote_request__mutmut_25": _TRUTHY.format("_hinted"),
    f"{NODE}.x\u01c1RaftNode\u01c1_on_prevote_request__mutmut_27": _TRUTHY.format("_may_defer"),
    f"{NODE}.x\u01c1RaftNode\u01c1_on_prevote_response__mutmut_22": _TRUTHY.format("_poll_won"),
    # the state file
    f"{_RS}_read_slots__mutmut_5": _COUNTS,
    f"{_RS}_read_slots__mutmut_6": _COUNTS,
    f"{_RS}_read_slots__mutmut_7": _COUNTS,
    f"{_RS}_read_slots__mutmut_51": _COUNTS,
    f"{_RS}_read_slots__mutmut_52": _COUNTS,
    f"{_RS}_read_slots__mutmut_53": _COUNTS,
    f"{_RS}_read_slots__mutmut_8": "the slot size returned with no intact slot is never used: load raises first",
    f"{_RS}_read_slots__mutmut_21": "`break` for `continue` on a slot size below the minimum or a file too short for the slot: whatever holds for slot 0 holds for slot 1 (same slot size, later offset)",
    f"{_RS}_read_slots__mutmut_19": "a slot header that ends the file leaves a zero-length body, which is refused either way (no envelope is empty); only the reason in the error differs",
    f"{_RS}_rewrite__mutmut_13": _SEQ,
    f"{_RS}save__mutmut_25": _SEQ,
    f"{_RS}save__mutmut_9": "the envelope's sequence field is never read from the state file (the slot has its own)",
    f"{_RS}_rewrite__mutmut_69": "O_DIRECTORY only makes the open fail on a non-directory, and the parent of the file just renamed into it is a directory",
    f"{_RS}_rewrite__mutmut_72": "the next in-place save opens the file itself when it holds no descriptor",
    f"{_RS}load__mutmut_14": "max over (sequence, index, sender, state) compares the sequence first, and the store never writes two slots with one sequence",
    f"{_RS}load__mutmut_16": "as __mutmut_14: the tuples' first items, the sequences, always differ",
    # authentication and policy
    f"{_FRESH}18": "for a jump of WINDOW or more the masked shift leaves exactly bit 0, the value the else branch gives",
    f"{_FRESH}24": _BITS + " (the mask becomes all ones)",
    f"{_FRESH}25": _BITS + " (the mask keeps one bit more)",
    f"{_FRESH}27": "a jump of exactly WINDOW: the masked shift gives 1, as the else branch does",
    "swarm.net.policy.x_may_send__mutmut_6": "sender 0 is the world, answered by the first branch",
    # the codec
    "swarm.net.codec.x\u01c1Codec\u01c1decode_uncounted__mutmut_4": _MSGPACK
    + " (raw=None reads as false)",
    "swarm.net.codec.x\u01c1Codec\u01c1decode_uncounted__mutmut_8": _MSGPACK + " (raw=False)",
    "swarm.net.codec.x\u01c1Codec\u01c1decode_uncounted__mutmut_9": _MSGPACK
    + " (strict_map_key=True)",
    "swarm.net.codec.x\u01c1Codec\u01c1decode_uncounted__mutmut_10": _MSGPACK + " (use_list=True)",
    "swarm.net.wirecode.x__scalar_check__mutmut_2": _STRICTER
    + " (only MAX_INT itself passes the int check)",
    "swarm.net.wirecode.x__scalar_check__mutmut_6": _OPT_CONVERTED,
    "swarm.net.wirecode.x__scalar_check__mutmut_7": _OPT_CONVERTED,
    "swarm.net.wirecode.x__scalar_check__mutmut_9": _OPT_CONVERTED,
    "swarm.net.wirecode.x__scalar_check__mutmut_8": _OPT_NONE,
    "swarm.net.wirecode.x__scalar_check__mutmut_10": _OPT_NONE
    + "; an optional scalar takes its converter, as in __mutmut_6",
    "swarm.net.wirecode.x__scalar_check__mutmut_11": _OPT_NONE,
    "swarm.net.wirecode.x__scalar_check__mutmut_12": "the inner check then tests None in place of the value, which fails it (None is neither int, float, bool nor str): anything but None goes to the plain decoder, which gives the same result",
    "swarm.net.wirecode.x__decode_parts__mutmut_4": _OPT_CONVERTED.replace(
        "an optional scalar part", "every scalar part"
    ),
    "swarm.net.wirecode.x__decode_parts__mutmut_5": _OPT_CONVERTED.replace(
        "an optional scalar part", "every scalar part"
    ),
    "swarm.net.wirecode.x__decode_parts__mutmut_13": _OPT_PART,
    "swarm.net.wirecode.x__decode_parts__mutmut_14": _OPT_PART,
    "swarm.net.wirecode.x__decode_parts__mutmut_17": _OPT_PART,
    "swarm.net.wirecode.x__encode_value__mutmut_1": "an optional part is then encoded by the optional type's own converter, which maps None to None and encodes anything else as the inner type's does: the same wire value",
    "swarm.net.wirecode.x__encode_value__mutmut_2": "as x__encode_value__mutmut_1",
    "swarm.net.wirecode.x__fixed_converters__mutmut_9": "a trailing comma after the names unpacks the same values for any number of parts (`a0, a1, = v` is `a0, a1 = v`), and with no parts the line is not written",
    "swarm.net.wirecode.x__fixed_converters__mutmut_18": "with no inline test the fast path is never taken and every value goes to the plain decoder, which the fast path equals: only slower",
    "swarm.net.wirecode.x__fixed_converters__mutmut_25": "the message is then built by its class's own __init__, the object the fast path builds by hand (tests/test_wirecode.py holds the two alike down to the order of the attributes): only slower",
    "swarm.net.wirecode.x__fixed_converters__mutmut_36": _ZIP,
    "swarm.net.wirecode.x__fixed_converters__mutmut_39": _ZIP,
    "swarm.net.wirecode.x__fixed_converters__mutmut_40": _ZIP,
    "swarm.net.wirecode.x__sequence_converters__mutmut_14": _STRICTER
    + " (a list of exactly MAX_SEQUENCE items, which the plain decoder accepts too)",
    "swarm.net.wirecode.x__sequence_converters__mutmut_20": "the plain decoder is reached only with a value it refuses (not a list, or longer than MAX_SEQUENCE), and it refuses None with the same WireError and message ('expected a bounded list')",
    "swarm.net.wirecode.x__sequence_converters__mutmut_12": "every list then takes the plain decoder, which the fast path equals value for value (tests/test_wirecode.py holds them equal, refusals included): only slower",
    # the DWA
    f"{_ADM}17": "at equality the open-water shortcut is exact by construction (the field is 1-Lipschitz up to a cell diagonal, which the bound includes): both branches admit every sample with a saturated clearance",
    f"{_ADM}39": "at here == static_min + a cell diagonal the lowered floor is min(static_min, here - diagonal) = static_min: the same floor",
    "agents.planner.critics.x\u01c1ClearanceCritic\u01c1score__mutmut_4": "braking_distance returns a float64 array, which np.asarray keeps as it is with or without the dtype",
    "agents.planner.critics.x\u01c1ClearanceCritic\u01c1score__mutmut_6": "as __mutmut_4",
    # the outcome
    "world.metrics.x_angular_gaps__mutmut_7": _DTYPE,
    "world.metrics.x_angular_gaps__mutmut_9": _DTYPE,
    "world.metrics.x_encircled__mutmut_7": _DTYPE,
    "world.metrics.x_encircled__mutmut_9": _DTYPE,
    "world.metrics.x_angular_gaps__mutmut_11": "numpy takes any negative size as the one unknown dimension: reshape(-2, 2) is reshape(-1, 2)",
    "world.metrics.x_encircled__mutmut_11": "as x_angular_gaps__mutmut_11",
    "world.metrics.x_encircled__mutmut_13": "with the early return gone, no AUVs still end in the no-ring return with the same fields (empty radial errors, 2 pi, not inside, 0)",
    "world.metrics.x_encircled__mutmut_116": _BOUND,
    "world.metrics.x_encircled__mutmut_130": _BOUND,
    "world.metrics.x_encircled__mutmut_138": _BOUND.replace("(1e-12)", "(1e-12 on the gap bound)"),
}

KILLED = {1, 3}
TIMEOUT = {36, 24, -24, 152, 255}  # the mutant hung the tests: killed by the timeout
SURVIVED = {0}
NO_TESTS = {5, 33}


def mutant_patterns(target: Target) -> list[str]:
    return [f"{f}__mutmut_*" for f in target.functions]


def results(target: Target) -> dict[str, int | None]:
    """Exit code of every mutant of the target's functions (None: not run yet)."""
    out: dict[str, int | None] = {}
    pats = mutant_patterns(target)
    for f in target.files:
        meta = REPO / "mutants" / f"{f}.meta"
        if not meta.exists():
            continue
        codes = json.loads(meta.read_text())["exit_code_by_key"]
        for name, code in codes.items():
            if any(fnmatch.fnmatchcase(name, p) for p in pats):
                out[name] = code
    return out


def diff_of(name: str) -> str:
    """The mutant's change, as `mutmut show` prints it (the +/- lines only)."""
    shown = subprocess.run(
        [sys.executable, "-m", "mutmut", "show", name],
        cwd=REPO,
        capture_output=True,
        text=True,
        check=False,
    ).stdout
    lines = [
        ln for ln in shown.splitlines() if ln[:1] in "+-" and not ln.startswith(("+++", "---"))
    ]
    return "\n".join(lines) or shown.strip()


@dataclass
class Tally:
    made: int = 0
    killed: int = 0
    timeout: int = 0
    equivalent: int = 0
    surviving: int = 0
    no_tests: int = 0
    other: int = 0  # suspicious, segfault: counted as surviving
    not_run: int = 0  # the run was stopped before it reached them


def summarise(selected: list[str]) -> tuple[dict[str, Tally], list[str], list[str]]:
    """Per target counts, the equivalent mutants and the surviving ones (names)."""
    tallies, equivalent, surviving = {}, [], []
    for key in selected:
        t = Tally()
        for name, code in sorted(results(TARGETS[key]).items()):
            t.made += 1
            if code in KILLED:
                t.killed += 1
            elif code in TIMEOUT:
                t.timeout += 1
            elif code in SURVIVED and name in EQUIVALENT:
                t.equivalent += 1
                equivalent.append(name)
            elif code in SURVIVED:
                t.surviving += 1
                surviving.append(name)
            elif code in NO_TESTS:
                t.no_tests += 1
                surviving.append(name)
            elif code is None:
                t.not_run += 1
            else:
                t.other += 1
                surviving.append(name)
        tallies[key] = t
    return tallies, equivalent, surviving


def render(
    tallies: dict[str, Tally],
    equivalent: list[str],
    surviving: list[str],
    secs: float,
    command: str,
    diffs: bool = True,
) -> str:
    rows = [
        "| target | files | mutants | killed | timeout | equivalent | surviving | no tests |"
        " not run |",
        "| --- | --- | ---: | ---: | ---: | ---: | ---: | ---: | ---: |",
    ]
    total = Tally()
    for key, t in tallies.items():
        files = ", ".join(f"`{f}`" for f in TARGETS[key].files)
        rows.append(
            f"| {key} | {files} | {t.made} | {t.killed} | {t.timeout} | {t.equivalent} |"
            f" {t.surviving + t.other} | {t.no_tests} | {t.not_run} |"
        )
        for field in vars(total):
            setattr(total, field, getattr(total, field) + getattr(t, field))
    rows.append(
        f"| **all** | | **{total.made}** | **{total.killed}** | **{total.timeout}** |"
        f" **{total.equivalent}** | **{total.surviving + total.other}** | **{total.no_tests}** |"
        f" **{total.not_run}** |"
    )
    out = [
        "# Mutation report: the safety paths",
        "",
        f"Command: `{command}` (mutmut, configured in pyproject.toml; targets and equivalent"
        " mutants in tools/mutation.py). "
        f"Wall time of this run: {secs / 60:.1f} min.",
        "",
        *rows,
        "",
        "## Equivalent mutants",
        "",
    ]
    if not equivalent:
        out.append("None.")
    for name in equivalent:
        out += [f"- `{name}`: {EQUIVALENT[name]}", ""]
        out += ["```diff", diff_of(name), "```", ""] if diffs else []
    out += ["", "## Surviving mutants", ""]
    if not surviving:
        out.append("None.")
    for name in surviving:
        out += [f"- `{name}`", ""]
        out += ["```diff", diff_of(name), "```", ""] if diffs else []
    return "\n".join(out).rstrip() + "\n"


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("targets", nargs="*", metavar="TARGET", help=f"{sorted(TARGETS)}; default all")
    ap.add_argument("--max-children", type=int, default=os.cpu_count() or 2)
    ap.add_argument(
        "--report",
        type=Path,
        help=f"write the report here (default with all targets: {REPORT.relative_to(REPO)})",
    )
    ap.add_argument("--no-run", action="store_true", help="report the last run's results")
    ap.add_argument("--quiet", action="store_true", help="print the table and survivors only")
    ap.add_argument("--no-diffs", action="store_true", help="name the mutants without their diffs")
    args = ap.parse_args(argv)
    unknown = sorted(set(args.targets) - set(TARGETS))
    if unknown:
        ap.error(f"unknown targets {unknown}; the targets are {sorted(TARGETS)}")
    selected = args.targets or list(TARGETS)
    patterns = [p for key in selected for p in mutant_patterns(TARGETS[key])]
    start = time.monotonic()
    if not args.no_run:
        cmd = [sys.executable, "-m", "mutmut", "run", "--max-children", str(args.max_children)]
        subprocess.run([*cmd, *patterns], cwd=REPO, check=False, stdout=subprocess.DEVNULL)
    secs = time.monotonic() - start
    tallies, equivalent, surviving = summarise(selected)
    command = "python tools/mutation.py" + "".join(f" {k}" for k in args.targets)
    text = render(tallies, equivalent, surviving, secs, command, not args.no_diffs)
    report = args.report or (REPORT if not args.targets else None)
    if report is not None:
        report.parent.mkdir(parents=True, exist_ok=True)
        report.write_text(text)
    print(
        text.split("## Equivalent mutants")[0] + text.split("## Surviving mutants")[1]
        if args.quiet
        else text
    )
    stale = [n for n in EQUIVALENT if n not in equivalent and _selected(n, selected)]
    if stale:
        print(f"equivalent mutants no longer surviving (remove them): {stale}", file=sys.stderr)
    return 1 if surviving or any(t.not_run for t in tallies.values()) else 0


def _selected(name: str, selected: list[str]) -> bool:
    pats = [p for key in selected for p in mutant_patterns(TARGETS[key])]
    return any(fnmatch.fnmatchcase(name, p) for p in pats)


if __name__ == "__main__":
    sys.exit(main())
