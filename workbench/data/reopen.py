"""Reopen one trial of a dataset: re-simulate it from the dataset's own settings (`rerun`), or play it back from its
stored series without physics (`replay`).

    tid = TrialId.parse_key("runs/d.parquet", "tennis_ball/stabilized/3")
    again = rerun(tid)             # the same trial, simulated again from the manifest's config and seed
    again.matches_dataset          # status equal and all 45 features bit-identical (NaN matching NaN)
    stored = replay(tid)           # from runs/d_series.parquet: no physics step

`rerun` takes everything that decides the result from the dataset: the config, the trial function and the
collection seed from the manifest (`workbench.data.provenance`), the trial's seed from its row (checked against
the seed derivation, `workbench.core.seeds.trial_seed`), and a user catalog from the manifest's config (or
`catalog=`, when it moved), refused when it is missing or an object's entry differs from its recorded fingerprint.
What may make a rerun differ without refusing it (another protocol version, another stable-grasp model, other
numerical libraries or CPU) is said in `Reopened.notices`. `workbench trial --from` is the command of both.
"""

from __future__ import annotations

import dataclasses
import math
import os
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import pandas as pd

from workbench.core.errors import CatalogError, ConfigError, DatasetError
from workbench.core.seeds import trial_seed
from workbench.data.parts import entry_fingerprint
from workbench.data.schema import EXTRA_PREFIX, KEY_COLUMNS, series_path
from workbench.data.trial_function import canonical_trial_fn_name, load_trial_fn
from workbench.data.trial_id import TrialId
from workbench.protocol.features import FEATURE_COLUMNS
from workbench.protocol.results import PHASES, PLACEMENT_COLUMNS, TrialResult
from workbench.protocol.series import SCENE_JOINT_COLUMNS, Tick
from workbench.sim.observation import Frame

__all__ = ["DEFAULT_TRIAL_FN", "SCENE_COLUMNS", "Reopened", "compare_features", "replay", "replay_frames", "rerun",
           "trial_config_of"]

#: The protocol's trial function, as a manifest names it; the only one `rerun` can watch (`on_tick`).
DEFAULT_TRIAL_FN = "workbench.protocol.trial:run_trial"


@dataclass
class Reopened:
    """A trial of a dataset, reopened.

    Attributes:
        trial_id: which trial.
        row: its dataset row (column -> value).
        result: the re-simulated trial (`rerun`), or the stored one rebuilt from the row and its series
            (`replay`): status, features, phase end times, placement, extras, and `series` (one row per control
            tick; None for a rerun without `record_series`).
        matches_dataset: `rerun`: the status is the row's and all 45 features equal the row's exactly (NaN
            matching NaN). `replay`: the stored series agrees with the row (its ticks' phases lie within the row's
            phase end times).
        largest_difference: `rerun`: the feature whose value differs most from the row's and by how much
            (absolute, degrees or counts; inf where one of the two is NaN), or None when all 45 are equal.
            `replay`: None.
        notices: what may make the rerun differ from the row without being refused (another protocol version or
            stable-grasp model, other libraries), or what a replay cannot show.
        replayed: True for `replay` (no physics stepped), False for `rerun`.
    """

    trial_id: TrialId
    row: dict[str, Any]
    result: TrialResult
    matches_dataset: bool
    largest_difference: tuple[str, float] | None
    notices: list[str] = field(default_factory=list)
    replayed: bool = False

    def summary(self) -> dict[str, Any]:
        """The reopened trial as strict JSON data: the id, the result's summary, the comparison with the row, and
        the notices. A NaN or infinite number (a failed trial's diagnostics; a difference where one side is NaN,
        with `one_is_nan` true) is written as null."""
        difference = None
        if self.largest_difference is not None:
            name, value = self.largest_difference
            finite = math.isfinite(value)
            difference = {"feature": name, "value": value if finite else None, "one_is_nan": not finite}
        return _strict({
            "trial_id": self.trial_id.key,
            "dataset": str(self.trial_id.dataset),
            "trial": self.trial_id.trial,
            "replayed": self.replayed,
            **self.result.summary(),
            "dataset_status": self.row["status"],
            "matches_dataset": bool(self.matches_dataset),
            "largest_difference": difference,
            "notices": list(self.notices),
        })


def _strict(value: Any) -> Any:
    """`value` with every NaN or infinite float replaced by None (JSON has neither)."""
    if isinstance(value, dict):
        return {k: _strict(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_strict(v) for v in value]
    if isinstance(value, float) and not math.isfinite(value):
        return None
    return value


# --------------------------------------------------------------------------------------------- comparison


def compare_features(row: dict[str, Any], result: TrialResult) -> tuple[bool, tuple[str, float] | None]:
    """Whether `result` reproduces `row`: the same status and all 45 features exactly equal, NaN matching NaN.

    Returns:
        (matches, the feature that differs most and its absolute difference, inf where one side is NaN; None when
        all 45 are equal).
    """
    again = result.to_row()
    largest: tuple[str, float] | None = None
    for name in FEATURE_COLUMNS:
        a, b = float(row[name]), float(again[name])
        if (math.isnan(a) and math.isnan(b)) or a == b:
            continue
        diff = math.inf if (math.isnan(a) or math.isnan(b)) else abs(a - b)
        if largest is None or diff > largest[1]:
            largest = (name, diff)
    return (row["status"] == result.status and largest is None), largest


# --------------------------------------------------------------------------------------------- the manifest's settings


def _without_none(value: Any) -> Any:
    if isinstance(value, dict):
        return {k: _without_none(v) for k, v in value.items() if v is not None}
    return value


def trial_config_of(manifest: dict[str, Any], where: str) -> Any:
    """The `TrialConfig` a dataset's manifest records (what every one of its trials was passed).

    Raises:
        DatasetError: the manifest records no config, or one this code cannot read (a setting since removed or
            renamed: the message names it).
    """
    from workbench.protocol.config import TrialConfig
    from workbench.protocol.settings import build

    recorded = manifest.get("config")
    if not isinstance(recorded, dict):
        raise DatasetError(f"dataset {where}: its manifest records no trial config; cannot re-simulate its trials")
    try:
        return build(TrialConfig, _without_none(recorded))
    except ConfigError as exc:
        raise DatasetError(f"dataset {where}: this code cannot rebuild the config its manifest records ({exc}); "
                           "re-simulate it with the workbench version that collected it") from None


def _with_catalog(config: Any, catalog: str | os.PathLike[str] | None, tid: TrialId,
                  manifest: dict[str, Any]) -> tuple[Any, list[str]]:
    """The config with the catalog the trial's object comes from, checked against its recorded fingerprint."""
    from workbench.objects.catalog import open_catalog

    notices: list[str] = []
    where = str(tid.dataset)
    takes_catalog = dataclasses.is_dataclass(config) and any(f.name == "catalog" for f in dataclasses.fields(config))
    if not takes_catalog:
        if catalog is not None:
            raise ConfigError(f"dataset {where}: its trial function was given no config with a catalog, so "
                              f"catalog={str(catalog)!r} cannot be passed to it; leave the catalog out")
        return config, notices
    if catalog is not None:
        config = dataclasses.replace(config, catalog=str(catalog))
    recorded = (manifest.get("object_fingerprints") or {}).get(tid.object)
    try:
        opened = open_catalog(config.catalog)
    except CatalogError as exc:
        named = "--catalog" if catalog is not None else "its manifest"
        raise DatasetError(
            f"dataset {where}: object {tid.object!r} comes from the user catalog {config.catalog} ({named}), which "
            f"cannot be opened ({exc}); pass the folder it moved to with --catalog (catalog=)"
        ) from None
    if tid.object not in opened:
        raise DatasetError(f"dataset {where}: object {tid.object!r} is not in the catalog {opened.path}; pass the user "
                           "catalog it was collected from with --catalog (catalog=)")
    now = entry_fingerprint(opened[tid.object])
    if recorded is not None and now is not None and now != recorded:
        if tid.object not in open_catalog(None):  # a user catalog's object: it is not the one collected
            raise DatasetError(
                f"dataset {where}: the catalog entry of object {tid.object!r} in {opened.path} differs from the one "
                f"its trials were collected with (fingerprint {recorded} -> {now}); pass the catalog it was "
                "collected from with --catalog (catalog=)"
            )
        notices.append(f"the built-in catalog entry of {tid.object!r} changed since the collection (fingerprint "
                       f"{recorded} -> {now}): the rerun uses the current one, so it may not match the row")
    return config, notices


def _environment_notices(manifest: dict[str, Any]) -> list[str]:
    from workbench.data.provenance import environment

    recorded = manifest.get("environment")
    if not isinstance(recorded, dict):
        return []
    now = environment()
    changed = [f"{k} {recorded.get(k)} -> {now.get(k)}" for k in sorted(now) if recorded.get(k) != now.get(k)]
    if not changed:
        return []
    return ["collected on another machine or library set (" + "; ".join(changed) + "): same seed, same bits holds "
            "on one environment, so the last bits may differ"]


def _protocol_notices(manifest: dict[str, Any], trial_fn: Any, config: Any) -> list[str]:
    from workbench.data.provenance import protocol_version, trial_fn_provenance

    notices = []
    recorded, now = manifest.get("protocol_version"), protocol_version(trial_fn)
    if recorded != now:
        notices.append(f"the dataset was collected with protocol version {recorded}, this code runs version {now}: "
                       "the rerun may not match the row")
    saved, current = manifest.get("provenance"), trial_fn_provenance(trial_fn, config)
    if isinstance(saved, dict) and isinstance(current, dict):
        for key in sorted(set(saved) | set(current)):
            if key != "protocol_version" and saved.get(key) != current.get(key):
                what = "the stable-grasp model" if "stable_grasp" in key else key
                notices.append(f"{what} differs from the collection's ({key} {saved.get(key)} -> "
                               f"{current.get(key)}): the rerun may not match the row")
    elif saved != current:
        notices.append(f"the trial function's provenance differs from the collection's ({saved!r} -> {current!r})")
    return notices


# --------------------------------------------------------------------------------------------- rerun


def rerun(trial_id: TrialId, *, catalog: str | os.PathLike[str] | None = None, record_series: bool = True,
          on_tick: Callable[[Tick], None] | None = None) -> Reopened:
    """Re-simulate one trial of a dataset from the dataset's own settings, and compare it with its row.

    Args:
        trial_id: the trial.
        catalog: the user catalog folder (or its catalog.json) the trial's object comes from, when it is not where
            the manifest says any more; None: the manifest's.
        record_series: keep the time series in `result.series`.
        on_tick: called at every control tick with a `Tick` (live viewers: the UI draws the rerun as it runs).

    Returns:
        The `Reopened` trial (`replayed` False).

    Raises:
        DatasetError: the dataset cannot be read, has no manifest, does not hold the trial (the message lists what
            it holds), records a config this code cannot rebuild, a row seed that its collection seed does not
            give, or a user catalog that is missing or whose entry for the object changed.
        ConfigError: `on_tick` with a dataset collected by another trial function than the protocol's.
    """
    frame, row = trial_id.load()
    where = str(trial_id.dataset)
    manifest = frame.attrs["workbench"]
    name = canonical_trial_fn_name(str(manifest.get("trial_fn", DEFAULT_TRIAL_FN)))
    # another trial function may have been passed no config (None, recorded as null): it gets None again
    config = trial_config_of(manifest, where) if name == DEFAULT_TRIAL_FN or manifest.get("config") else None
    expected_seed = trial_seed(int(manifest.get("seed", 0)), trial_id.object, trial_id.trial)
    if "seed" in manifest and int(row["seed"]) != expected_seed:
        raise DatasetError(f"dataset {where}: trial {trial_id.key} has seed {row['seed']}, but its collection seed "
                           f"{manifest['seed']} gives {expected_seed}; the row was not collected by this manifest")
    trial_fn = load_trial_fn(name)
    if on_tick is not None and name != DEFAULT_TRIAL_FN:
        raise ConfigError(f"dataset {where} was collected by trial function {name!r}; only {DEFAULT_TRIAL_FN} "
                          "calls back on every tick, so it cannot be watched (on_tick=None reruns it)")
    config, notices = _with_catalog(config, catalog, trial_id, manifest)
    notices += _protocol_notices(manifest, trial_fn, config)
    notices += _environment_notices(manifest)
    if name == DEFAULT_TRIAL_FN:
        result = trial_fn(trial_id.object, trial_id.condition, int(row["seed"]), config=config,
                          record_series=record_series, on_tick=on_tick)
    else:
        result = trial_fn(trial_id.object, trial_id.condition, int(row["seed"]), config=config,
                          record_series=record_series)
    matches, largest = compare_features(row, result)
    return Reopened(trial_id=trial_id, row=row, result=result, matches_dataset=matches, largest_difference=largest,
                    notices=notices, replayed=False)


# --------------------------------------------------------------------------------------------- replay


def _stored_series(trial_id: TrialId) -> pd.DataFrame:
    """The trial's rows of the dataset's series table (read for that trial only), without the key columns."""
    import pyarrow as pa
    import pyarrow.parquet as pq

    path = series_path(trial_id.dataset)
    if not path.is_file():
        raise DatasetError(f"dataset {trial_id.dataset} has no series table ({path} does not exist), so its trials "
                           "cannot be replayed; collect it with --series, or re-simulate the trial (without --replay)")
    filters = [("object", "=", trial_id.object), ("condition", "=", trial_id.condition),
               ("trial", "=", trial_id.trial)]
    try:
        table = pq.read_table(path, filters=filters)
    except (OSError, pa.ArrowException) as exc:
        raise DatasetError(f"cannot read {path} as a series table: {exc}") from None
    series = table.replace_schema_metadata(None).to_pandas()
    if series.empty:
        raise DatasetError(f"{path} holds no series of trial {trial_id.key} (the trial recorded none); re-simulate it "
                           "instead (without --replay)")
    return series.drop(columns=list(KEY_COLUMNS)).reset_index(drop=True)


def _stored_result(trial_id: TrialId, row: dict[str, Any], series: pd.DataFrame) -> TrialResult:
    """The trial's `TrialResult` as the dataset stores it: its row, and its series."""
    ok = row["status"] == "ok"
    return TrialResult(
        object_key=trial_id.object, condition=trial_id.condition, seed=int(row["seed"]), status=row["status"],
        message=row.get("message") or "",
        features={c: float(row[c]) for c in FEATURE_COLUMNS} if ok else {},
        placement={c: float(row[c]) for c in PLACEMENT_COLUMNS if c in row},
        phase_end_s={p: float(row[f"t_{p}_end_s"]) for p in PHASES
                     if f"t_{p}_end_s" in row and math.isfinite(float(row[f"t_{p}_end_s"]))},
        wall_time_s=float(row.get("wall_time_s", math.nan)), sim_time_s=float(row.get("sim_time_s", math.nan)),
        step_time_s=float(row.get("step_time_s", math.nan)),
        extras={k[len(EXTRA_PREFIX):]: float(v) for k, v in row.items()
                if k.startswith(EXTRA_PREFIX) and isinstance(v, float) and math.isfinite(v)},
        series=series,
    )


def _phases_agree(result: TrialResult, series: pd.DataFrame) -> list[str]:
    """Where the series' ticks disagree with the row's phase end times (empty when they agree).

    A tick of phase p is recorded before p ends and at or after the phase before it ended.
    """
    problems = []
    ends = result.phase_end_s
    order = [p for p in PHASES if p in ends]
    for phase, ticks in series.groupby("phase", sort=False):
        if phase not in ends:
            if phase != result.series["phase"].iloc[-1]:  # the last phase of a failed trial may lack its end
                problems.append(f"phase {phase!r} has ticks but no end time in the row")
            continue
        start = ends[order[order.index(phase) - 1]] if order.index(phase) > 0 else -math.inf
        t = ticks["t_s"]
        if t.max() > ends[phase] + 1e-9 or t.min() < start - 1e-9:
            problems.append(f"phase {phase!r}: ticks at {t.min():.3f}-{t.max():.3f} s, the row has it from "
                            f"{start:.3f} to {ends[phase]:.3f} s")
    return problems


#: Series columns a viewer needs to draw the scene: the time, the object's pose, every hand joint's angle.
SCENE_COLUMNS: tuple[str, ...] = ("t_s", "obj_x_m", "obj_y_m", "obj_z_m", "obj_qx", "obj_qy", "obj_qz", "obj_qw",
                                  *SCENE_JOINT_COLUMNS)


def replay(trial_id: TrialId) -> Reopened:
    """Play one trial back from the dataset's stored series, without stepping physics.

    Args:
        trial_id: the trial of a dataset collected with `--series` (`collect(series=True)`).

    Returns:
        The `Reopened` trial (`replayed` True): `result` rebuilt from the row (status, features, phases,
        placement, extras) with the stored series; `matches_dataset` says whether the series' phases agree with
        the row's phase end times.

    Raises:
        DatasetError: the dataset cannot be read, has no manifest, does not hold the trial, has no series table,
            or its series table holds none of this trial.
    """
    _, row = trial_id.load()
    series = _stored_series(trial_id)
    result = _stored_result(trial_id, row, series)
    notices = _phases_agree(result, series)
    agree = not notices
    missing = [c for c in SCENE_COLUMNS if c not in series.columns]
    if missing:
        notices.append("the stored series lacks the scene's columns (the hand's joint_*_rad angles, the object's obj_* "
                       "pose: collected before the series recorded them), so a viewer cannot draw this replay")
    return Reopened(trial_id=trial_id, row=row, result=result, matches_dataset=agree, largest_difference=None,
                    notices=notices, replayed=True)


def replay_frames(series: pd.DataFrame) -> list[Frame]:
    """The scene at every tick of a stored series, as a live viewer receives it (`Tick.frame`), without physics.

    The hand's link poses come from the series' joint angles by PyBullet's forward kinematics (the joints are
    set, `resetJointState`, never stepped), on a client of its own that is closed at the end; the object's pose
    is the series' `obj_*` columns.

    Args:
        series: a stored series (`replay(...).result.series`), with `SCENE_COLUMNS`.

    Returns:
        One `Frame` per row: `time_s` from `t_s`, `links` (link -> (7,) position m, quaternion xyzw),
        `object_pose` (7,).

    Raises:
        DatasetError: the series lacks scene columns (it was recorded before they were; the message names them).
    """
    from workbench.core.bullet import pybullet as p
    from workbench.sim.env import HandEnv

    missing = [c for c in SCENE_COLUMNS if c not in series.columns]
    if missing:
        raise DatasetError(f"the series lacks the scene's columns {', '.join(missing[:4])}"
                           f"{' and more' if len(missing) > 4 else ''} (recorded before the series carried them); "
                           "re-simulate the trial to see it")
    env = HandEnv()
    try:
        hand = env.world.hand
        joints = [(hand.joint_index[c[len("joint_"):-len("_rad")]], c) for c in SCENE_JOINT_COLUMNS]
        angles = series[[c for _, c in joints]].to_numpy(dtype=float)
        poses = series[list(SCENE_COLUMNS[1:8])].to_numpy(dtype=float)
        times = series["t_s"].to_numpy(dtype=float)
        frames = []
        for k in range(len(series)):
            for (index, _), q in zip(joints, angles[k].tolist()):
                p.resetJointState(hand.body, index, q, physicsClientId=hand.client)
            frames.append(Frame(time_s=float(times[k]), links=env.frame().links, object_pose=poses[k].copy()))
        return frames
    finally:
        env.close()
