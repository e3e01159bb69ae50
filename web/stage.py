"""The stage and playback: the queue of trial requests from every browser tab and the one scene they share.

- `TrialStage`: a request waits until the trial before it has been simulated *and* played back, so trials
  never interleave in the scene; listeners (`StageListener`) receive the frames to show.
- `PlaybackClock`: paces playback (real time, faster, or as fast as simulated) and can be paused.

Nothing here imports viser: the logic is tested without a browser (tests/test_web_logic.py).
"""

from __future__ import annotations

import collections
import itertools
import math
import threading
import time
import traceback
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any, Protocol

from workbench.web.limits import ServeLimits
from workbench.web.trial_worker import TrialRecording, TrialRequest, TrialWorker
from workbench.core.errors import ConfigError


class PlaybackClock:
    """Maps wall time to the simulated time to show, at a speed, with pauses.

    Args:
        speed: simulated seconds per wall second (> 0); `math.inf` shows the newest frame.
        now: the wall time (s, monotonic) at which playback starts.
    """

    def __init__(self, speed: float = 1.0, now: float | None = None):
        self._check(speed)
        self.speed = float(speed)
        self._anchor_wall = time.monotonic() if now is None else now
        self._anchor_sim = 0.0
        self.paused = False
        self.paused_since: float | None = None

    @staticmethod
    def _check(speed: float) -> None:
        if not (speed > 0 and not math.isnan(speed)):
            raise ConfigError.out_of_range("speed", speed, "> 0 (inf: as fast as simulated)")

    def sim_time(self, now: float) -> float:
        """The simulated time (s since the first frame) due at wall time `now`; inf when unpaced."""
        if self.paused:
            return self._anchor_sim
        if math.isinf(self.speed):
            return math.inf
        return self._anchor_sim + (now - self._anchor_wall) * self.speed

    def pause(self, now: float, *, shown_s: float | None = None) -> None:
        """Freeze playback at what is shown (`shown_s`, s since the first frame) when the clock is ahead of it:
        unpaced, or past frames the simulation has not sent yet. Without `shown_s`, at the clock's own time."""
        if not self.paused:
            current = self.sim_time(now)
            if shown_s is not None:
                current = min(current, shown_s)
            elif math.isinf(current):
                current = self._anchor_sim
            self._anchor_sim = current
            self._anchor_wall = now
            self.paused, self.paused_since = True, now

    def resume(self, now: float) -> None:
        if self.paused:
            self._anchor_wall = now
            self.paused, self.paused_since = False, None

    def set_speed(self, speed: float, now: float, *, shown_s: float | None = None) -> None:
        """Change speed without a jump: continue from what is shown (`shown_s`, or the clock's own time)."""
        self._check(speed)
        current = self.sim_time(now)
        if math.isinf(current):
            current = shown_s if shown_s is not None else self._anchor_sim
        self._anchor_sim, self._anchor_wall = current, now
        self.speed = float(speed)

    def seek(self, sim_s: float, now: float) -> None:
        self._anchor_sim, self._anchor_wall = max(0.0, sim_s), now


class StageListener(Protocol):
    """What the stage tells the tabs (called from the stage thread)."""

    def on_queue_changed(self, waiting: Sequence[TrialRequest], current: TrialRecording | None) -> None: ...

    def on_trial_start(self, rec: TrialRecording) -> None: ...

    def on_trial_frame(self, rec: TrialRecording, index: int) -> None: ...

    def on_trial_end(self, rec: TrialRecording) -> None: ...


@dataclass
class StageStats:
    """Figures of the last trials (for `workbench.web.measure` and the docs).

    Attributes:
        shown: frames pushed to listeners during the current or last trial.
        push_times: wall times of those pushes (s, monotonic), the last 2000.
        submit_to_first_push_s: per trial, time from its request being taken off the queue to its first push.
    """

    shown: int = 0
    push_times: collections.deque = field(default_factory=lambda: collections.deque(maxlen=2000))
    submit_to_first_push_s: list[float] = field(default_factory=list)

    def rate_hz(self) -> float:
        """Mean push rate over the recorded pushes (Hz)."""
        t = list(self.push_times)
        return (len(t) - 1) / (t[-1] - t[0]) if len(t) > 2 and t[-1] > t[0] else 0.0


class TrialStage:
    """The trial queue and the stage: one trial simulated and played back at a time, for every tab.

    Args:
        worker: runs the trials.
        listener: told about the queue, each frame to show, and each trial's end.
        display_hz: the most frames pushed per second (the scene's update rate).
        history: finished trials kept for replay.
        trial_timeout_s: a trial that streams nothing for this long is abandoned (the worker restarted).
        max_pause_with_waiters_s: a paused trial resumes by itself after this long if others are waiting.
        limits: trials waiting or running per tab and in all (None: no limit).
    """

    def __init__(self, worker: TrialWorker, listener: StageListener, *, display_hz: float = 30.0,
                 history: int = 20, trial_timeout_s: float = 120.0, max_pause_with_waiters_s: float = 30.0,
                 limits: ServeLimits | None = None):
        if not display_hz > 0:
            raise ConfigError.out_of_range("display_hz", display_hz, "> 0 Hz")
        self.worker = worker
        self.listener = listener
        self.period_s = 1.0 / display_hz
        self.trial_timeout_s = trial_timeout_s
        self.max_pause_with_waiters_s = max_pause_with_waiters_s
        self.limits = limits
        self.finished: collections.deque[TrialRecording] = collections.deque(maxlen=history)
        self.stats = StageStats()
        self._waiting: collections.deque[TrialRequest] = collections.deque()
        self._cond = threading.Condition()
        self._ids = itertools.count(1)
        self._current: TrialRecording | None = None
        self._clock: PlaybackClock | None = None
        self.shown_index = -1  # the current trial's frame shown last
        self._stop = False
        self._thread = threading.Thread(target=self._loop, name="trial-stage", daemon=True)
        self._thread.start()

    # -- requests --------------------------------------------------------------------------------------------
    def submit(self, *, object_key: str, condition: str, seed: int, client_id: int = -1,
               speed: float = 1.0, reopen: tuple[str, str] | None = None) -> tuple[TrialRequest, int]:
        """Queue a trial. Returns the request and how many trials are ahead of it (0: it starts now).

        `reopen` (dataset path, "object/condition/trial") re-simulates a dataset's trial instead (`TrialRequest`).

        Raises:
            LimitError: the tab or the server already has as many trials waiting or running as `limits` allow.
        """
        PlaybackClock._check(speed)
        with self._cond:
            if self.limits is not None:
                outstanding = list(self._waiting) + ([self._current.request] if self._current is not None else [])
                self.limits.check_trial(mine=sum(r.client_id == client_id for r in outstanding),
                                        total=len(outstanding))
            request = TrialRequest(object_key, condition, int(seed), client_id, float(speed), next(self._ids),
                                   reopen=reopen)
            ahead = len(self._waiting) + (1 if self._current is not None else 0)
            self._waiting.append(request)
            self._cond.notify_all()
        self._notify_queue()
        return request, ahead

    def cancel_waiting(self, client_id: int) -> int:
        """Drop a tab's waiting requests (it closed); returns how many."""
        with self._cond:
            keep = [r for r in self._waiting if r.client_id != client_id]
            n = len(self._waiting) - len(keep)
            self._waiting = collections.deque(keep)
        if n:
            self._notify_queue()
        return n

    def waiting(self) -> list[TrialRequest]:
        with self._cond:
            return list(self._waiting)

    @property
    def current(self) -> TrialRecording | None:
        return self._current

    def position(self, request_id: int) -> int | None:
        """Trials ahead of a waiting request (None if it is not waiting)."""
        with self._cond:
            for k, r in enumerate(self._waiting):
                if r.request_id == request_id:
                    return k + (1 if self._current is not None else 0)
        return None

    # -- playback controls of the current trial --------------------------------------------------------------
    def _owns(self, client_id: int | None) -> bool:
        rec = self._current
        return rec is not None and (client_id is None or rec.request.client_id == client_id)

    def pause(self, client_id: int | None = None) -> bool:
        """Pause the current trial's playback (only its owner, unless client_id is None)."""
        with self._cond:
            if not self._owns(client_id) or self._clock is None:
                return False
            self._clock.pause(time.monotonic(), shown_s=self._shown_s())
            self._cond.notify_all()
            return True

    def resume(self, client_id: int | None = None) -> bool:
        with self._cond:
            if not self._owns(client_id) or self._clock is None:
                return False
            self._clock.resume(time.monotonic())
            self._cond.notify_all()
            return True

    def _shown_s(self) -> float | None:
        """The current trial's frame shown last (s since its first frame; None before the first)."""
        rec, i = self._current, self.shown_index
        return rec.frames[i].t_s - rec.frames[0].t_s if rec is not None and i >= 0 else None

    @property
    def paused(self) -> bool:
        return self._clock is not None and self._clock.paused

    def set_speed(self, speed: float, client_id: int | None = None) -> bool:
        with self._cond:
            if not self._owns(client_id) or self._clock is None:
                return False
            self._clock.set_speed(speed, time.monotonic(), shown_s=self._shown_s())
            self._cond.notify_all()
            return True

    # -- the stage thread ------------------------------------------------------------------------------------
    def _notify_queue(self) -> None:
        try:
            self.listener.on_queue_changed(self.waiting(), self._current)
        except Exception:  # noqa: BLE001 - a listener's bug must not stop the stage
            traceback.print_exc()

    def _call(self, name: str, *args: Any) -> None:
        try:
            getattr(self.listener, name)(*args)
        except Exception:  # noqa: BLE001
            traceback.print_exc()

    def _loop(self) -> None:
        while True:
            with self._cond:
                while not self._waiting and not self._stop:
                    self._cond.wait()
                if self._stop:
                    return
                request = self._waiting.popleft()
                rec = TrialRecording(request)
                self._current = rec
                self._clock = PlaybackClock(request.speed)
                self.shown_index = -1
            taken = time.monotonic()
            self._notify_queue()
            self._call("on_trial_start", rec)
            self.worker.run(rec)
            self._play(rec, taken)
            with self._cond:
                self.finished.appendleft(rec)
                self._current, self._clock = None, None
            self._call("on_trial_end", rec)
            self._notify_queue()

    def _play(self, rec: TrialRecording, taken: float) -> None:
        """Push the due frames of one trial to the listener until it has ended and all were shown."""
        shown, started, first = -1, False, True
        n_seen, last_arrival = 0, time.monotonic()
        self.stats.shown = 0
        self.stats.push_times.clear()
        next_push = time.monotonic()
        while not self._stop:
            now = time.monotonic()
            n = len(rec)
            if n != n_seen or rec.done:
                n_seen, last_arrival = n, now
            elif now - last_arrival > self.trial_timeout_s:
                self.worker.abandon(rec, f"the trial sent nothing for {self.trial_timeout_s:.0f} s and was stopped")
            with self._cond:
                clock = self._clock
                if n and not started:
                    clock.seek(0.0, now)  # real time starts with the first frame
                    started = True
                if clock.paused and self._waiting and now - (clock.paused_since or now) > \
                        self.max_pause_with_waiters_s:
                    clock.resume(now)  # others are waiting: a forgotten pause must not block them
                due = clock.sim_time(now)
            target = n - 1 if math.isinf(due) else rec.index_at(due)
            if target > shown and now >= next_push:
                shown = target
                self.shown_index = shown
                self.stats.shown += 1
                self.stats.push_times.append(now)
                if first:
                    self.stats.submit_to_first_push_s.append(now - taken)
                    first = False
                self._call("on_trial_frame", rec, shown)
                next_push += self.period_s  # a fixed cadence; after a stall start again from now, no burst
                if next_push < now - self.period_s:
                    next_push = now + self.period_s
            if rec.done and shown >= len(rec) - 1:
                return
            wait = max(0.001, min(self.period_s, next_push - time.monotonic()))
            if shown >= len(rec) - 1 and not rec.done:
                rec.wait(wait)  # everything received is shown: wait for the simulation
            else:
                time.sleep(wait)

    def close(self) -> None:
        with self._cond:
            self._stop = True
            self._waiting.clear()
            self._cond.notify_all()
        self._thread.join(timeout=3.0)
