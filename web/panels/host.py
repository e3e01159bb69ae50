"""What a tab's panels need from the server they belong to: `SessionHost` and the settings it carries.

`workbench.web.app.WorkbenchApp` provides both (tests/test_web_session.py checks it); the panels (`workbench.web.panels.*`) and
`workbench.web.session.Session` use nothing else of the app, so the tab never imports the app.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any, Protocol

import numpy as np

from workbench.web.background import BatchJob, EvaluationJob
from workbench.web.geometry import Frame
from workbench.web.limits import ServeLimits
from workbench.web.live import RecognizerCache
from workbench.web.stage import TrialStage
from workbench.web.uploads import UploadSettings
from workbench.objects.catalog import Catalog


class ServeSettings(Protocol):
    """The server settings a tab reads (`workbench.web.app.ServeConfig` provides them)."""

    dataset: Path | None
    plot_hz: float
    batch_workers: int
    trial_config: Any
    limits: ServeLimits
    uploads: UploadSettings
    root: Path

    def allowed_dirs(self) -> tuple[Path, ...]: ...


class SessionHost(Protocol):
    """What a tab needs from the server it belongs to (`workbench.web.app.WorkbenchApp` provides it).

    The tab sends its requests through these; the server calls the tab's `on_*` methods back.
    """

    config: ServeSettings
    catalog: Catalog
    rest: Frame
    stabilized_ready: bool
    stage: TrialStage
    batch: BatchJob | None
    last_dataset: Path | None
    recognizers: RecognizerCache

    @property
    def eval_root(self) -> Path: ...

    def start_batch(self, *, objects: Sequence[str], trials: int, conditions: Sequence[str], seed: int,
                    workers: int, out: Path | None = None) -> BatchJob: ...

    def add_object(self, *, filename: str, content: bytes, key: str, mass_kg: float, softness: str,
                   scale: float) -> tuple[Any, Any]: ...

    def cancel_batch(self) -> None: ...

    def start_evaluation(self, dataset: Path, *, curve_repeats: int = 10) -> EvaluationJob: ...

    def dataset_default(self) -> Path | None: ...

    def model_figure(self, *, refresh: bool = False) -> tuple[np.ndarray | None, str]: ...
