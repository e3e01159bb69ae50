"""The bounded soak of the web UI on 127.0.0.1 (`workbench.web.soak`, also `python -m workbench.web.soak`): three tabs of a
headless Chromium queue 30 trials in all through the access token, under the server's default limits, and one
of them runs a small collection meanwhile. Real trials through the real worker process, with the protocol's
waits shortened (`workbench.web.soak.short_trial`) so that the test takes about a minute, not the trials' physics.
"""

from __future__ import annotations

from pathlib import Path

import pytest

from workbench.web.measure import CHROMIUM
from workbench.web.soak import soak
from workbench.protocol.results import STATUSES

pytestmark = [
    pytest.mark.slow,
    pytest.mark.browser,
    pytest.mark.skipif(not Path(CHROMIUM).exists(), reason=f"{CHROMIUM} is missing (apt-get install chromium)"),
]

#: The most the server's resident memory may grow from the end of the first trial to the end of the last (MB).
#: The stage keeps the last 20 trials for replay (`TrialStage(history=20)`): with the short protocol a trial is
#: about 90 frames, about 1 MB in the server, so some 20 MB of growth is expected (25 MB measured); the rest is
#: slack for the allocator. A leak of a few MB per trial would exceed it within the 30 trials.
RSS_GROWTH_BOUND_MB = 50.0


def test_three_tabs_queue_thirty_trials_and_collect_while_the_server_stays_sound():
    report = soak(tabs=3, trials=30, batch_trials=2)
    print("\n".join(report.lines()))
    # every trial ended, completed or failed with a status the UI shows; none was over the default limits
    assert report.trials_ended == 30, report.lines()
    assert report.trials_ok + sum(report.failures.values()) == 30
    assert set(report.failures) <= set(STATUSES) | {"error"}
    assert report.refused == 0
    assert report.seeds_as_asked  # no click lost or merged: seed k ran once, for the tab that asked
    assert report.trials_ok >= 20  # the short protocol still completes most trials (29 of 30 measured)
    assert report.batch_state == "done"
    # memory bounded, nothing left behind, and the server still serves a new tab and exits cleanly
    assert report.rss_last_mb - report.rss_first_mb <= RSS_GROWTH_BOUND_MB, report.lines()
    assert report.processes_during <= 2  # its simulation worker and multiprocessing's resource tracker
    assert report.processes_left == 0
    assert report.page_answered
    assert report.server_exit == 0
