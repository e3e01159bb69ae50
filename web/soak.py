"""A bounded soak of the web UI: `python -m workbench.web.soak [--tabs 3] [--trials 30] [--batch-trials 2]`.

Starts `workbench serve` on a free 127.0.0.1 port with an access token, opens `--tabs` tabs in headless Chromium
(through the token in the printed address), queues `--trials` trials in all from them, round robin, as fast as
simulated, and starts a small collection from the Batch tab of the last tab while they run. When every trial
has ended and the collection is done it opens one more tab, stops the server with Ctrl-C and prints:

- trials ended, completed and failed (each failure with its status), and whether the collection finished;
- the server's resident memory (VmRSS) after the first and after the last trial;
- wall time per queued trial: from the first click to the end of the last trial, divided by the trials;
- processes: those the server started, alive once the collection is done (its simulation worker, and
  multiprocessing's resource tracker), and alive after the server stopped (should be 0). Every process the server
  starts inherits a marker in its environment, so a grandchild that lost its parent is found too.

The trials are real trials through the real worker process, with the protocol's waits shortened
(`short_trial`: 1.7 s simulated instead of 6.2 s) so that the soak measures queueing, playback and memory rather
than physics. The collection runs the full protocol (`workbench collect`). tests/test_web_soak.py runs it.
"""

from __future__ import annotations

import argparse
import os
import re
import sys
import threading
import time
import urllib.request
import uuid
from collections.abc import Sequence
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

from workbench.web.measure import CHROMIUM, CLICK_JS, ServerProcess, choose, launch_chromium, text_input, wait_for_scene

#: The environment variable that marks the server's processes.
MARK_ENV = "WORKBENCH_SOAK_MARK"
TRIAL_LINE = re.compile(r"workbench serve: trial #(\d+) (.+?), seed (\d+) \(tab (\d+)\): (\w+)")


def short_trial(object_key: str, condition: str, seed: int, *, config: Any = None, on_tick: Any = None) -> Any:
    """`workbench.protocol.trial.run_trial` with the protocol's waits shortened (stabilize 0.3 s, reference moves
    0.2 s, squeeze wait 0.3 s, wrap 0.3 s of which 0.1 s distal closure): the same phases and controllers,
    1.7 s simulated instead of 6.2 s."""
    from workbench.protocol.trial import TrialConfig, run_trial

    base = config or TrialConfig()
    protocol = replace(base.protocol, stabilize_s=0.3, reference_move_s=0.2, squeeze_wait_s=0.3, wrap_s=0.3,
                       wrap_distal_s=0.1)
    return run_trial(object_key, condition, seed, config=replace(base, protocol=protocol), on_tick=on_tick)


#: Waits in the page until viser's GUI message throttle has sent what is pending. viser's page sends every GUI
#: input and button click through one sender throttled to 50 ms that keeps only the latest pending message
#: (client/src/WebsocketUtils.ts, makeThrottledMessageSender): a seed typed and a click made within one window
#: lose the seed, two clicks lose one. A page timer set after the throttle's fires after it, however late the busy
#: page runs its timers, so the next input waits for this.
SETTLE_JS = "() => new Promise(resolve => setTimeout(resolve, 120))"


def settle(page: Any) -> None:
    """Let the page send its pending GUI message before the next input (see `SETTLE_JS`)."""
    page.evaluate(SETTLE_JS)


def rss_mb(pid: int) -> float:
    """A process's resident memory (MB, VmRSS of /proc/<pid>/status)."""
    for line in Path(f"/proc/{pid}/status").read_text().splitlines():
        if line.startswith("VmRSS:"):
            return int(line.split()[1]) / 1024.0
    raise RuntimeError(f"no VmRSS for process {pid}")


def marked_processes(mark: str) -> list[int]:
    """Process ids whose environment carries `MARK_ENV=mark` (only this user's processes are readable)."""
    needle = f"{MARK_ENV}={mark}".encode()
    found = []
    for entry in os.scandir("/proc"):
        if not entry.name.isdigit():
            continue
        try:
            environ = Path(entry.path, "environ").read_bytes()
        except OSError:  # gone, or another user's
            continue
        if needle in environ.split(b"\0"):
            found.append(int(entry.name))
    return sorted(found)


@dataclass
class SoakReport:
    """What `soak` measured (see the module docstring)."""

    tabs: int
    trials_queued: int
    trials_ended: int = 0
    trials_ok: int = 0
    failures: dict[str, int] = field(default_factory=dict)
    refused: int = 0
    seeds_as_asked: bool = False
    batch_state: str = "not started"
    rss_first_mb: float = float("nan")
    rss_last_mb: float = float("nan")
    s_per_trial: float = float("nan")
    processes_during: int = -1
    processes_left: int = -1
    page_answered: bool = False
    server_exit: int | None = None
    server_log: list[str] = field(default_factory=list, repr=False)

    def lines(self) -> list[str]:
        failed = ", ".join(f"{n} {status}" for status, n in sorted(self.failures.items())) or "none"
        return [
            f"tabs: {self.tabs}",
            f"trials queued: {self.trials_queued}; ended: {self.trials_ended}; completed: {self.trials_ok}; "
            f"failed: {failed}; refused: {self.refused}; each the seed and tab asked: "
            f"{'yes' if self.seeds_as_asked else 'NO'}",
            f"collection from the browser: {self.batch_state}",
            f"server RSS after the first trial: {self.rss_first_mb:.0f} MB; after the last: {self.rss_last_mb:.0f} "
            f"MB ({self.rss_last_mb - self.rss_first_mb:+.0f} MB)",
            f"wall time per queued trial: {self.s_per_trial:.2f} s",
            f"server processes alive after the collection: {self.processes_during} besides the server; after it "
            f"stopped: {self.processes_left}",
            f"a new tab answered afterwards: {'yes' if self.page_answered else 'NO'}; server exit status: "
            f"{self.server_exit}",
        ]


def _watch_rss(server: ServerProcess, n: int, report: SoakReport, times: dict[str, float],
               stop: threading.Event) -> None:
    """Sample the server's RSS when the first and the n-th trial have ended (polls its log)."""
    pid = server.process.pid  # type: ignore[union-attr]
    first_done = False
    while not stop.wait(0.05):
        ended = len(server.log(TRIAL_LINE.pattern))
        if ended >= 1 and not first_done:
            report.rss_first_mb, first_done = rss_mb(pid), True
        if ended >= n:
            report.rss_last_mb = rss_mb(pid)
            times["last_end"] = time.monotonic()
            return


def soak(*, tabs: int = 3, trials: int = 30, batch_trials: int = 2, object_key: str = "tennis_ball",
         timeout_s: float = 600.0, stall_s: float = 120.0, runs_dir: Path | None = None, progress: Any = None) -> SoakReport:
    """Run the soak (see the module docstring) and return its figures.

    Args:
        tabs: browser tabs (>= 1).
        trials: trials queued in all, spread round robin over the tabs.
        batch_trials: trials per object of the collection started from the browser (0: no collection).
        object_key: the object of every trial and of the collection.
        timeout_s: the longest the trials and the collection may take together (s).
        stall_s: stop waiting when no trial has ended for this long (s).
        runs_dir: where the collection goes (None: a temporary directory).
        progress: called with a line at each step (None: silent).
    """
    say = progress or (lambda line: None)
    import tempfile

    from playwright.sync_api import sync_playwright

    report = SoakReport(tabs=tabs, trials_queued=trials)
    mark = uuid.uuid4().hex
    here = str(Path(__file__).resolve().parent.parent)
    pythonpath = os.pathsep.join(p for p in (here, os.environ.get("PYTHONPATH", "")) if p)
    with tempfile.TemporaryDirectory(prefix="workbench-soak-") as tmp:
        runs = Path(runs_dir or tmp)
        server = ServerProcess(args=["--runs-dir", str(runs), "--trial-fn", "workbench.web.soak:short_trial", "--token"],
                               env={MARK_ENV: mark, "PYTHONPATH": pythonpath})
        stop = threading.Event()
        times: dict[str, float] = {}
        try:
            server.start()
            with sync_playwright() as pw, launch_chromium(pw) as browser:
                browser.set_default_timeout(300_000)  # a safety net: every wait is for a state
                pages = [browser.new_page() for _ in range(tabs)]
                say(f"server up at {server.url}; opening {tabs} tabs")
                for page in pages:
                    wait_for_scene(page, server.url, timeout_ms=300_000)
                    for label, option in (("object", object_key), ("condition", "benchmark"),
                                          ("speed", "as fast as simulated")):
                        choose(page, label, option)
                        settle(page)
                watcher = threading.Thread(target=_watch_rss, args=(server, trials, report, times, stop),
                                           daemon=True)
                watcher.start()
                say("tabs ready; queueing trials")
                times["first_click"] = time.monotonic()
                for k in range(trials):
                    page = pages[k % tabs]
                    text_input(page, "seed").fill(str(k))
                    settle(page)
                    if not page.evaluate(CLICK_JS, "Run trial"):
                        raise RuntimeError("no Run trial button")
                    settle(page)
                if batch_trials:
                    page = pages[-1]
                    page.get_by_role("tab", name="Batch").click()
                    text_input(page, "objects").fill(object_key)
                    settle(page)
                    text_input(page, "trials per object").fill(str(batch_trials))
                    settle(page)
                    choose(page, "conditions", "benchmark")
                    settle(page)
                    text_input(page, "worker processes").fill("1")
                    settle(page)
                    page.get_by_role("button", name="Start collection").click()
                    report.batch_state = "running"
                say("trials queued; waiting for them to end")
                deadline = time.monotonic() + timeout_s
                ended, last_change = 0, time.monotonic()
                while watcher.is_alive() and time.monotonic() < deadline:
                    watcher.join(0.5)
                    now_ended = len(server.log(TRIAL_LINE.pattern))
                    if now_ended != ended:
                        ended, last_change = now_ended, time.monotonic()
                    elif time.monotonic() - last_change > stall_s:
                        say(f"no trial ended for {stall_s:.0f} s; {ended} of {trials} ended")
                        break
                if batch_trials:
                    done = pages[-1].get_by_text(re.compile(r"^Done\. Collected|Collection (failed|cancelled)"))
                    try:
                        done.first.wait_for(timeout=max(1_000, 1000 * (deadline - time.monotonic())))
                        text = done.first.inner_text()
                        # done, and it was the collection asked for (one object, one condition)
                        report.batch_state = "done" if f"1 objects × benchmark × {batch_trials} trials" in text \
                            else text
                    except Exception as exc:  # noqa: BLE001 - reported as the collection's state
                        report.batch_state = f"not finished ({type(exc).__name__})"
                say(f"trials ended; collection {report.batch_state}")
                report.refused = sum(page.get_by_text("Refused:").count() for page in pages)
                report.processes_during = len([p for p in marked_processes(mark) if p != server.process.pid])
                fresh = browser.new_page()
                wait_for_scene(fresh, server.url, timeout_ms=120_000)
                with urllib.request.urlopen(server.url.split("/?")[0] + "/", timeout=30) as response:
                    report.page_answered = response.status == 200
                for page in (*pages, fresh):
                    page.close()
        finally:
            stop.set()
            report.server_exit = server.stop()
        report.server_log = list(server.lines)
        ends = [TRIAL_LINE.search(line) for line in server.log(TRIAL_LINE.pattern)]
        report.trials_ended = len(ends)
        for m in ends:
            if m.group(5) == "ok":
                report.trials_ok += 1
            else:
                report.failures[m.group(5)] = report.failures.get(m.group(5), 0) + 1
        # each click ran the trial it asked for, from the tab that asked: seed k from tab k mod tabs
        tab_ids = sorted({int(m.group(4)) for m in ends})
        report.seeds_as_asked = sorted(int(m.group(3)) for m in ends) == list(range(trials)) and all(
            tab_ids.index(int(m.group(4))) == int(m.group(3)) % tabs for m in ends) and len(tab_ids) == tabs
        if "last_end" in times:
            report.s_per_trial = (times["last_end"] - times["first_click"]) / trials
        deadline = time.monotonic() + 10
        while marked_processes(mark) and time.monotonic() < deadline:
            time.sleep(0.2)
        report.processes_left = len(marked_processes(mark))
    return report


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m workbench.web.soak", description=__doc__.split("\n\n")[0])
    parser.add_argument("--tabs", type=int, default=3)
    parser.add_argument("--trials", type=int, default=30)
    parser.add_argument("--batch-trials", type=int, default=2)
    args = parser.parse_args(argv)
    if not Path(CHROMIUM).exists():
        print(f"{CHROMIUM} is missing", file=sys.stderr)
        return 2
    report = soak(tabs=args.tabs, trials=args.trials, batch_trials=args.batch_trials,
                  progress=lambda line: print(f"soak: {line}", file=sys.stderr, flush=True))
    print("\n".join(report.lines()))
    return 0


if __name__ == "__main__":
    sys.exit(main())
