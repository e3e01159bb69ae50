"""The UI's background jobs: batch collections and evaluations, each a `workbench` command in a subprocess.

- `BatchJob`: `workbench collect` in a subprocess (its own session, so Ctrl-C on the server does not reach it
  half-way); progress is the count of finished trial parts in `<out>.parts/`; cancel terminates it.
- `EvaluationJob`: `workbench evaluate --json --out` in a subprocess; the report is read back from the JSON.

Both are a `SubprocessJob`: one state machine (running -> done, failed or cancelled) under one lock, since the
monitor thread and the tabs poll the same job.

Each command runs as `workbench --result PATH ...`: its outcome (status, error line, summary) comes back as
that JSON file, written atomically by `workbench.commands.cli`, never scraped from what it prints.

Nothing here imports viser: the logic is tested without a browser (tests/test_web_logic.py).
"""

from __future__ import annotations

import ctypes
import json
import os
import signal
import subprocess
import sys
import tempfile
import threading
import time
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Literal

from workbench.core.command_result import RESULT_FORMAT
from workbench.data.dataset import completed_trials


def _die_with_parent() -> None:  # pragma: no cover - runs in the child between fork and exec
    """Ask Linux to SIGTERM this child when the server dies (prctl PR_SET_PDEATHSIG)."""
    try:
        ctypes.CDLL("libc.so.6", use_errno=True).prctl(1, signal.SIGTERM)
    except (OSError, AttributeError):
        pass


JobState = Literal["idle", "running", "done", "failed", "cancelled"]


class _Subprocess:
    """A `workbench` command in its own session, stoppable as a process group, that hands back its outcome as
    a file: it runs as `workbench --result PATH ...` (`workbench.commands.cli`), and `result()` reads that JSON.

    Its stdout is discarded and its stderr kept only as a log for a developer (`log()`); neither is parsed.

    Args:
        command: the command and its arguments, e.g. `("collect", "--objects", ...)`.
        cwd: the working directory (None: the server's).
    """

    def __init__(self, command: Sequence[str], *, cwd: str | os.PathLike | None = None):
        self._dir = tempfile.TemporaryDirectory(prefix="workbench-job-")
        self.result_path = Path(self._dir.name) / "result.json"
        self.command = command[0]
        self.argv = _cli(self.result_path, *command)
        self._stderr = tempfile.TemporaryFile()
        self.started = time.monotonic()
        self.ended: float | None = None
        env = dict(os.environ, PYTHONUNBUFFERED="1")
        self.process = subprocess.Popen(self.argv, stdout=subprocess.DEVNULL, stderr=self._stderr, cwd=cwd,
                                        env=env, start_new_session=True, preexec_fn=_die_with_parent)

    def poll(self) -> int | None:
        code = self.process.poll()
        if code is not None and self.ended is None:
            self.ended = time.monotonic()
        return code

    def stop(self, timeout_s: float = 5.0) -> None:
        """Terminate the whole process group (the collection's worker processes too)."""
        if self.process.poll() is not None:
            return
        for sig, wait in ((signal.SIGTERM, timeout_s), (signal.SIGKILL, timeout_s)):
            try:
                os.killpg(self.process.pid, sig)
            except ProcessLookupError:
                break
            try:
                self.process.wait(wait)
                break
            except subprocess.TimeoutExpired:
                continue
        self.poll()

    def result(self) -> dict[str, Any] | None:
        """The command's outcome file (`workbench.core.command_result.RESULT_FORMAT`), or None if it wrote none (it
        was killed) or wrote something else."""
        try:
            data = json.loads(self.result_path.read_text(encoding="utf-8"))
        except (OSError, ValueError):
            return None
        if not isinstance(data, dict) or data.get("format") != RESULT_FORMAT:
            return None
        return data

    def failure(self, code: int) -> str:
        """Why the command failed: the error line of its outcome file, else its exit status."""
        result = self.result()
        message = result.get("message") if result is not None else None
        return message if isinstance(message, str) and message else \
            f"workbench {self.command} exited with status {code}"

    def summary(self) -> dict[str, Any]:
        """The summary of a command that succeeded ({} if there is none)."""
        result = self.result()
        summary = result.get("summary") if result is not None else None
        return summary if isinstance(summary, dict) else {}

    def log(self, limit: int = 4000) -> str:
        """The tail of its stderr (for a developer; results come from `result()`)."""
        self._stderr.flush()
        self._stderr.seek(0)
        return self._stderr.read()[-limit:].decode(errors="replace")


def _cli(result: Path, *args: str) -> list[str]:
    return [sys.executable, "-m", "workbench.commands.cli", "--result", str(result), *args]


@dataclass(frozen=True)
class BatchSpec:
    """A batch collection request (validated by `workbench.web.validation.parse_batch`).

    Attributes:
        objects: object keys.
        trials: trials per object and condition (>= 1).
        conditions: conditions.
        seed: collection seed (>= 0).
        workers: worker processes (>= 1).
        out: the dataset path (.parquet).
        collect_args: further `workbench collect` options (the server's `--catalog`, `--config`).
    """

    objects: tuple[str, ...]
    trials: int
    conditions: tuple[str, ...]
    seed: int
    workers: int
    out: Path
    collect_args: tuple[str, ...] = ()

    @property
    def total(self) -> int:
        return len(self.objects) * len(self.conditions) * self.trials


class SubprocessJob:
    """A `workbench` command in the background (`_Subprocess`) and the state machine of its outcome, under one lock.

    `state` starts "running" and changes once: to "done" or "failed" when `poll` finds the process ended (done:
    it exited with 0, its output exists and `_finish` accepts it; failed otherwise, `message` saying why), or to
    "cancelled" by `cancel`. Each job says what its output is (`_output`), what a success leaves
    (`_finish`) and what a cancel says (`_cancelled`); the monitor thread and the tabs may poll it at once.

    Args:
        command: the command and its arguments, e.g. `("collect", "--objects", ...)`.
    """

    def __init__(self, command: Sequence[str]):
        self.state: JobState = "running"
        self.message = ""
        self._lock = threading.Lock()
        self._proc = _Subprocess(command)

    def _output(self) -> Path:
        """The file a successful run leaves."""
        raise NotImplementedError  # pragma: no cover - each job defines it

    def _finish(self) -> tuple[JobState, str]:
        """The state and message of a run that exited with 0 and left its output (called under the lock)."""
        raise NotImplementedError  # pragma: no cover - each job defines it

    def _cancelled(self) -> str:
        """The message of a cancelled run, once its processes are stopped (called under the lock)."""
        raise NotImplementedError  # pragma: no cover - each job defines it

    def poll(self) -> JobState:
        """Update and return the state."""
        with self._lock:
            if self.state != "running":
                return self.state
            code = self._proc.poll()
            if code is None:
                return self.state
            if code == 0 and self._output().exists():
                self.state, self.message = self._finish()
            else:
                self.state, self.message = "failed", self._proc.failure(code)
            return self.state

    def cancel(self) -> None:
        """Stop the command and its process group (a job that has ended stays as it is)."""
        with self._lock:
            if self.state != "running":
                return
            self._proc.stop()
            self.state, self.message = "cancelled", self._cancelled()

    @property
    def elapsed_s(self) -> float:
        end = self._proc.ended or time.monotonic()
        return end - self._proc.started

    def wait(self, timeout_s: float) -> JobState:
        """Poll until the job ends or `timeout_s` (s) pass; returns the state."""
        deadline = time.monotonic() + timeout_s
        while self.poll() == "running" and time.monotonic() < deadline:
            time.sleep(0.1)
        return self.state


class BatchJob(SubprocessJob):
    """One `workbench collect` run in the background; its message is the collection's summary line.

    Args:
        spec: what to collect.
    """

    def __init__(self, spec: BatchSpec):
        self.spec = spec
        command = ("collect", "--objects", ",".join(spec.objects), "--trials", str(spec.trials),
                    "--conditions", ",".join(spec.conditions), "--out", str(spec.out), "--seed", str(spec.seed),
                    "--workers", str(spec.workers), "--csv", "--no-progress", *spec.collect_args)
        spec.out.parent.mkdir(parents=True, exist_ok=True)
        super().__init__(command)

    @property
    def parts_dir(self) -> Path:
        from workbench.data.dataset import parts_dir

        return parts_dir(self.spec.out)

    @property
    def csv_path(self) -> Path:
        from workbench.data.dataset import csv_path

        return csv_path(self.spec.out)

    def progress(self) -> tuple[int, int]:
        """(finished trials, total trials)."""
        done = self.spec.total if self.state == "done" else min(completed_trials(self.spec.out), self.spec.total)
        return done, self.spec.total

    def _output(self) -> Path:
        return self.spec.out

    def _finish(self) -> tuple[JobState, str]:
        return "done", str(self._proc.summary().get("text", ""))

    def _cancelled(self) -> str:
        """The finished trials stay in the parts directory."""
        done = completed_trials(self.spec.out)
        return (f"cancelled after {done} of {self.spec.total} trials; they are kept in {self.parts_dir} and the same "
                "batch started again resumes from them")


class EvaluationJob(SubprocessJob):
    """`workbench evaluate` on a dataset, in the background; the report and its plots land in a directory.

    Once done, `report` is the JSON report and `text` the report's text as the command printed it.

    Args:
        dataset: the dataset file (.parquet or .csv).
        out_dir: where the JSON report and the PNGs go (created).
        seed: split seed (>= 0).
        curve_repeats: random splits per point of the accuracy-versus-training-trials curve (>= 0).
    """

    def __init__(self, dataset: str | os.PathLike, *, out_dir: str | os.PathLike, seed: int = 0,
                 curve_repeats: int = 10):
        self.dataset = Path(dataset)
        self.out_dir = Path(out_dir)
        self.out_dir.mkdir(parents=True, exist_ok=True)
        self.json_path = self.out_dir / "report.json"
        self.report: dict[str, Any] | None = None
        self.text = ""
        super().__init__(("evaluate", str(self.dataset), "--json", str(self.json_path), "--out", str(self.out_dir),
                          "--seed", str(seed), "--curve-repeats", str(curve_repeats)))

    def _output(self) -> Path:
        return self.json_path

    def _finish(self) -> tuple[JobState, str]:
        try:
            self.report = json.loads(self.json_path.read_text())
        except (OSError, json.JSONDecodeError) as exc:
            return "failed", f"cannot read the report {self.json_path}: {exc}"
        self.text = str(self._proc.summary().get("text", ""))
        return "done", ""

    def _cancelled(self) -> str:
        return "evaluation cancelled"

    def image(self, name: str) -> Path | None:
        path = self.out_dir / name
        return path if path.exists() else None
