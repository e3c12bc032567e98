"""What the user of `swarm launch` sees: event lines, the status line, the final report.

Everything goes to stderr but the report, which goes to stdout (a table, or one
JSON object with `--json`). On a terminal the status line is redrawn in place
and events are printed above it; otherwise both are plain lines, the status
less often. `--quiet` drops the status and event lines. Children's stderr goes
to log files in the swarm's run directory, next to the registry file, kept (and
named in the report) when something went wrong, removed after a clean run.
"""

from __future__ import annotations

import contextlib
import json
import shutil
import sys
import time
from collections.abc import Iterable
from pathlib import Path
from typing import Any

from swarm.ops.monitor import Monitor, View
from swarm.ops.supervisor import Child


class Console:
    """Prints to the user; reads the swarm's `View` for the time stamps."""

    def __init__(self, view: View, quiet: bool, as_json: bool, tty: bool | None = None) -> None:
        self.view = view
        self.quiet = quiet
        self.as_json = as_json
        self.tty = sys.stderr.isatty() if tty is None else tty
        self.events: list[str] = []
        self._status_shown = False
        self.t0 = time.monotonic()

    @property
    def status_period(self) -> float:
        """Seconds between status lines: redrawn often on a terminal, seldom in a log."""
        return 0.5 if self.tty else 5.0

    def started(self, swarm: str, n_auvs: int, scenario: str, speed: float) -> None:
        if not self.quiet:
            print(
                f"swarm {swarm}: world + {n_auvs} AUVs "
                f"({scenario}, speed {speed:g}); Ctrl-C stops all",
                file=sys.stderr,
            )

    def event(self, text: str) -> None:
        w = self.view.world
        stamp = f"t={w.t:6.1f} s" if w is not None else f"+{time.monotonic() - self.t0:5.1f} s"
        line = f"  {stamp}  {text}"
        self.events.append(line)
        if self.quiet:
            return
        if self.tty:
            print("\r\033[K" + line, file=sys.stderr, flush=True)
        else:
            print(line, file=sys.stderr, flush=True)

    def status_line(self, monitor: Monitor) -> str:
        w = self.view.world
        live = monitor.live()
        lead = monitor.leader()
        t = f"t {w.t:6.1f} s" if w is not None else "t      - s"
        if w is not None and not w.started:
            t = "waiting for AUVs"
        ld = f"leader AUV{lead[0]} term {lead[1]}" if lead else "leader -"
        err = w.encirclement_error_m if w is not None else None
        enc = f"encirclement {err:6.1f} m" if err is not None else "encirclement -"
        behind = f" | behind {w.behind_s:.1f} s" if w is not None and w.behind_s > 0.2 else ""
        return f"  {t} | {ld} | live {live}/{len(monitor.ids)} | {enc}{behind}"

    def show_status(self, monitor: Monitor) -> None:
        # Once the world has announced the result the AUV nodes exit on their own: a status
        # line then would read "live 0/5" as if every AUV had been lost. The result follows.
        if self.quiet or self.view.result is not None:
            return
        if self.tty:
            print("\r\033[K" + self.status_line(monitor), end="", file=sys.stderr, flush=True)
            self._status_shown = True
        else:
            print(self.status_line(monitor), file=sys.stderr, flush=True)

    def clear_status(self) -> None:
        if self.tty and self._status_shown:
            print("\r\033[K", end="", file=sys.stderr, flush=True)

    def show_log_tail(self, c: Child) -> None:
        try:
            lines = c.log.read_text(errors="replace").splitlines()[-15:]
        except OSError:
            lines = []
        self.clear_status()
        print(f"swarm: {c.name} log ({c.log}):", file=sys.stderr)
        for ln in lines:
            print(f"  | {ln}", file=sys.stderr)

    def report(
        self,
        swarm: str,
        children: Iterable[Child],
        result_file: Path,
        logdir: Path,
        stop_reason: str,
        exit_code: int,
    ) -> int:
        """Print the result (the world's file, else what it announced); the exit status.

        The run directory with the logs is removed after a clean run (a result, no crash).
        """
        from swarm.mission.result import format_result_table

        children = list(children)
        result: dict[str, Any] | None = None
        if result_file.exists():
            with contextlib.suppress(OSError, json.JSONDecodeError):
                result = json.loads(result_file.read_text(encoding="utf-8"))
        if result is None and self.view.result is not None:
            result = self.view.result.to_json()
        dropped: dict[str, int] = dict(result.get("dropped", {})) if result else {}
        for st in self.view.nodes.values():
            for c in st.dropped:
                dropped[c.name] = dropped.get(c.name, 0) + c.n
        lost = {c.node: c.state for c in children if c.name != "world" and c.state != "exited"}
        clean = exit_code != 1 and result is not None
        if clean:
            shutil.rmtree(logdir, ignore_errors=True)
        if result is not None:
            result["dropped"] = dropped
            result.setdefault("live", {})
            result["live"].update(
                {
                    "swarm": swarm,
                    "stop": stop_reason,
                    "restarts": {c.node: c.restarts for c in children if c.restarts},
                    "processes_lost": lost,
                }
            )
        if self.as_json:
            out = result if result is not None else {"swarm": swarm, "stop": stop_reason}
            print(json.dumps(out))
        else:
            if result is not None:
                print(format_result_table(result))
                if dropped:
                    print("  dropped         " + ", ".join(f"{k} {v}" for k, v in dropped.items()))
            print(f"  stop            {stop_reason or '-'}")
            if not clean:
                print(f"  logs            {logdir}")
        if exit_code == 0 and result is None:
            return 1
        return exit_code
