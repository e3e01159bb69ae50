"""How much one `workbench serve` does for its browsers: queued trials per tab and in all, the size of a
collection started from the browser (one collection runs at a time for the whole server, `WorkbenchApp`).

The limits are set by `workbench serve` flags, shown in the UI (`ServeLimits.describe`), and a request over one
is refused with a `LimitError` that names the limit and its flag. Nothing here imports viser.
"""

from __future__ import annotations

from dataclasses import dataclass

from workbench.core.errors import ConfigError, LimitError


def _trials(n: int) -> str:
    return f"{n} trial{'' if n == 1 else 's'}"


@dataclass(frozen=True)
class ServeLimits:
    """The server's limits.

    The defaults: a trial plays back in about 6-7 s at real-time speed (6.2 s simulated, `ProtocolConfig`), so
    10 queued trials are about a minute of one tab's turn and 30 about three and a half minutes of waiting for
    the last in line; a collection of 1,200 trials is the paper's whole dataset (30 objects x 20 trials x 2
    conditions).

    Attributes:
        max_queued_per_tab: trials one tab may have waiting or running at once (>= 1).
        max_queued: trials all tabs together may have waiting or running (>= max_queued_per_tab).
        max_collection_trials: the most trials of a collection started from the browser, objects x conditions
            x trials per object (>= 1).
    """

    max_queued_per_tab: int = 10
    max_queued: int = 30
    max_collection_trials: int = 1200

    def __post_init__(self) -> None:
        for name in ("max_queued_per_tab", "max_queued", "max_collection_trials"):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, int) or value < 1:
                raise ConfigError.out_of_range(name, value, "a whole number >= 1")
        if self.max_queued < self.max_queued_per_tab:
            raise ConfigError.out_of_range("max_queued", self.max_queued,
                                           f">= max_queued_per_tab={self.max_queued_per_tab}")

    def check_trial(self, *, mine: int, total: int) -> None:
        """Refuse one more trial when the tab has `mine` and all tabs `total` trials waiting or running.

        Raises:
            LimitError: the tab's or the server's limit is reached.
        """
        if mine >= self.max_queued_per_tab:
            raise LimitError(f"this tab already has {_trials(mine)} waiting or running, the most one tab may have "
                             f"on this server (--max-queued-per-tab {self.max_queued_per_tab}); queue more when "
                             "one has finished")
        if total >= self.max_queued:
            raise LimitError(f"the server already has {_trials(total)} waiting or running from all tabs, its limit "
                             f"(--max-queued {self.max_queued}); try again when one has finished")

    def check_collection(self, *, objects: int, conditions: int, trials: int) -> None:
        """Refuse a collection larger than `max_collection_trials`.

        Raises:
            LimitError: objects x conditions x trials exceeds the limit.
        """
        total = objects * conditions * trials
        if total > self.max_collection_trials:
            raise LimitError(f"a collection started from the browser may have at most {self.max_collection_trials}"
                             f" trials on this server (--max-collection-trials); this one has {objects} objects x "
                             f"{conditions} condition{'s' if conditions != 1 else ''} x {trials} trials = {total}")

    def describe(self, what: str = "all", *, markdown: bool = True) -> str:
        """The limits as a line for the UI (markdown, italic) or the console (`what`: "trials", "collection" or
        "all")."""
        parts = []
        if what in ("trials", "all"):
            parts.append(f"up to {_trials(self.max_queued_per_tab)} waiting or running per tab and "
                         f"{self.max_queued} for all tabs together")
        if what in ("collection", "all"):
            parts.append(f"one collection at a time, of at most {self.max_collection_trials} trials")
        text = "limits of this server: " + "; ".join(parts) + "."
        return f"_{text[0].upper()}{text[1:]}_" if markdown else text
