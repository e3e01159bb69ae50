"""Demonstrations of stable grasps, made in simulation, and the fit of the stable-grasp model.

The paper's demonstrations were judged stable by visual inspection (no net momentum, no unstable contacts, far
from joint limits). Here each candidate grasp is judged by measured criteria that stand for that inspection:

1. the hand grasps the object (approach, then stabilization at the initial grip with the candidate's targets
   alpha_o^r and Theta_np);
2. a perturbation pushes the object sideways, both ways (a force of half its weight plus 0.3 N, 0.25 s each way,
   horizontal and perpendicular to the pinch axis);
3. the grasp is stable when: the object stayed in hand; it moved less than `max_shift_m` under the perturbation;
   its mean speed over the last 0.1 s is below `max_speed_m_s` (no net momentum); both force errors stayed below
   `max_force_error_n` in RMS over the hold (steady contacts); every finger joint is at least `min_margin_deg`
   from its limits.

For each (object, placement) the `keep` stable candidates that moved least are kept. `demonstrate` (the command
`workbench demonstrate`, `workbench.commands.demonstrate`) samples candidate targets (seeded), writes
`demonstrations.csv` and fits the 2-component GMM to `gmm.json`, by default in `./stable_grasp/` of the current
directory (never into the installed package). The committed model is regenerated from the repository's top with
`workbench demonstrate --out data/stable_grasp/demonstrations.csv --model data/stable_grasp/gmm.json`.
"""

from __future__ import annotations

from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pandas as pd

from workbench.core import paths
from workbench.core.bullet import pybullet as p
from workbench.core.errors import ConfigError
from workbench.core.seeds import check_seed, trial_seed
from workbench.sim.env import PINCH_FINGERS, HandEnv, PhysicsDiverged
from workbench.protocol.trial import ScriptedProtocol, TrialConfig, TrialFailed
from workbench.protocol.stable_grasp import COLUMNS, OUTPUT_MOTORS, StableGraspModel, write_text_atomic

#: Hard objects spanning the set's pinch widths (27-75 mm) and shapes (box, sphere, cylinder).
DEMO_OBJECTS: tuple[str, ...] = ("wood_cube", "pudding_box", "golf_ball", "potted_meat_can", "plum", "racquetball",
                                 "rubiks_cube", "peach", "tennis_ball", "tomato_soup_can", "orange", "apple")
#: The committed demonstrations (read only: the package may be installed where it cannot, and must not, write).
DEFAULT_DEMOS = paths.STABLE_GRASP_DIR / "demonstrations.csv"

#: Ranges of the candidate targets (rad): object position and non-proximal joints.
CANDIDATE_RANGES: dict[str, tuple[float, float]] = {
    "alpha_ref_rad": (1.35, 1.70),
    "thumb_opposition": (1.0, 1.57),
    "thumb_distal": (0.0, 1.2),
    "middle_distal": (0.0, 1.2),
}


@dataclass(frozen=True)
class StabilityCriteria:
    """Thresholds standing for the paper's visual inspection of a stable grasp.

    Attributes:
        max_shift_m: largest object displacement under the perturbation (m).
        max_speed_m_s: largest mean object speed over the last 0.1 s after it (m/s).
        max_force_error_n: largest RMS fingertip force error over the hold (N).
        min_margin_deg: smallest distance of any thumb or middle joint to its limits (deg).
    """

    max_shift_m: float = 0.008
    max_speed_m_s: float = 0.01
    max_force_error_n: float = 0.6
    min_margin_deg: float = 3.0


def _candidates(rng: np.random.Generator, n: int) -> list[tuple[float, dict[str, float]]]:
    out = []
    for _ in range(n):
        alpha = rng.uniform(*CANDIDATE_RANGES["alpha_ref_rad"])
        theta = {m: float(rng.uniform(*CANDIDATE_RANGES[m])) for m in OUTPUT_MOTORS}
        out.append((float(alpha), theta))
    return out


def judge_candidate(object_key: str, placement_seed: int, alpha_ref: float, theta_np: dict[str, float], *,
                    config: TrialConfig | None = None,
                    criteria: StabilityCriteria = StabilityCriteria()) -> dict:
    """Grasp, stabilize with the given targets, perturb, and measure the stability criteria."""
    config = config or TrialConfig()
    env = HandEnv(config.env)
    trial = ScriptedProtocol(env, "benchmark", config=config, targets=(alpha_ref, theta_np), stop_after="stabilize")
    row = {"object": object_key, "placement_seed": placement_seed, "alpha_ref_rad": alpha_ref,
           **{f"{m}_rad": v for m, v in theta_np.items()}}
    try:
        trial.run(object_key, placement_seed)
        pc = trial.pc
        s = trial.sense()
        d = s["d"]
        start = env.object_position_m()
        mass = env.object_spec.mass_kg
        thumb_pad, middle_pad = env.pad_points()
        axis = (middle_pad - thumb_pad) / np.linalg.norm(middle_pad - thumb_pad)
        side = np.cross(np.array([0.0, 0.0, 1.0]), axis)
        side /= np.linalg.norm(side)
        push = (0.5 * mass * config.world.physics.gravity_m_s2 + 0.3) * side
        shift, errors = 0.0, []
        n_ticks = int(round(0.25 / env.dt_ctrl_s))
        for sign in (1.0, -1.0, 0.0, 0.0):
            env.push(sign * push if sign else None)
            for _ in range(n_ticks):
                s = trial.sense()
                trial.check_held(s)
                trial.pinch_control(s, trial.alpha_target, pc.grip_init_n)
                errors.append([trial.f_ref[f] - s["force"][f] for f in PINCH_FINGERS])
                env.step()
                shift = max(shift, float(np.linalg.norm(env.object_position_m() - start)))
        env.push(None)
        speed = trial.object_speed_m_s()
        rms = float(np.sqrt(np.mean(np.square(errors))))
        hand = env.hand
        q = hand.joint_positions()  # ground truth: how far each joint is from its limits
        margin = min(min(q[j] - hand.joint_lower[j], hand.joint_upper[j] - q[j])
                     for j in q if j.startswith(("thumb_", "middle_")) and j != "middle_0")
        row.update({"d_m": d, "held": True, "shift_m": shift, "speed_m_s": speed, "force_rms_n": rms,
                    "margin_deg": float(np.degrees(margin)), "alpha_reached_rad": trial.sense()["alpha"]})
    except (TrialFailed, PhysicsDiverged) as exc:
        row.update({"d_m": np.nan, "held": False, "shift_m": np.nan, "speed_m_s": np.nan, "force_rms_n": np.nan,
                    "margin_deg": np.nan, "alpha_reached_rad": np.nan,
                    "failure": getattr(exc, "status", "physics_error")})
    finally:
        env.close()
    row["stable"] = bool(row["held"] and row["shift_m"] <= criteria.max_shift_m
                         and row["speed_m_s"] <= criteria.max_speed_m_s
                         and row["force_rms_n"] <= criteria.max_force_error_n
                         and row["margin_deg"] >= criteria.min_margin_deg)
    return row


def _judge(args: tuple) -> dict:
    *task, config = args
    return judge_candidate(*task, config=config)


def demonstrate(*, objects=DEMO_OBJECTS, placements: int = 3, candidates: int = 16, keep: int = 2, seed: int = 0,
                workers: int = 2, out_csv: Path | None = None, out_model: Path | None = None,
                n_components: int = 2, config: TrialConfig | None = None) -> tuple[pd.DataFrame, StableGraspModel]:
    """Judge candidate grasps, keep the best stable ones per (object, placement), fit and save the GMM.

    `config` (default `TrialConfig()`) is every judged trial's; its `catalog` may name a user catalog.

    Args:
        out_csv: the demonstrations CSV (None: `stable_grasp/demonstrations.csv` of the current directory).
        out_model: the fitted GMM, JSON, with a README.md beside it (None: `stable_grasp/gmm.json` of the cwd).

    Returns:
        (every judged candidate as a DataFrame, the fitted model).
    """
    seed = check_seed(seed)
    out_csv = Path(out_csv) if out_csv is not None else paths.default_demonstrations_dir() / "demonstrations.csv"
    out_model = Path(out_model) if out_model is not None else paths.default_demonstrations_dir() / "gmm.json"
    if min(placements, candidates, workers, keep) < 1:
        raise ConfigError(f"placements, candidates, keep and workers must be >= 1 (got {placements}, {candidates}, "
                          f"{keep}, {workers})")
    tasks = []
    for key in objects:
        for k in range(placements):
            # the demonstration domain: never the placement of an evaluation trial (`trial_seed`)
            pseed = trial_seed(seed, key, k, domain="demonstration")
            rng = np.random.default_rng(pseed)
            for alpha, theta in _candidates(rng, candidates):
                tasks.append((key, pseed, alpha, theta, config))
    if workers == 1:
        rows = [_judge(t) for t in tasks]
    else:
        import multiprocessing as mp
        with ProcessPoolExecutor(workers, mp_context=mp.get_context("spawn")) as ex:
            rows = list(ex.map(_judge, tasks, chunksize=4))
    judged = pd.DataFrame(rows)
    stable = judged[judged["stable"]]
    best = stable.sort_values("shift_m").groupby(["object", "placement_seed"], sort=True).head(keep)
    best = best.sort_values(["object", "placement_seed"]).reset_index(drop=True)
    if len(best) < 2 * n_components:
        raise ConfigError(f"only {len(best)} stable demonstrations out of {len(judged)} candidates; need at least "
                          f"{2 * n_components}: widen the candidate ranges or add candidates")
    demos = pd.DataFrame({"d_m": best["d_m"], "alpha_ref_rad": best["alpha_ref_rad"],
                          "thumb_opposition_rad": best["thumb_opposition_rad"],
                          "thumb_distal_rad": best["thumb_distal_rad"], "middle_distal_rad": best["middle_distal_rad"],
                          "object": best["object"], "placement_seed": best["placement_seed"],
                          "shift_m": best["shift_m"]})
    write_text_atomic(out_csv, demos.to_csv(index=False, float_format="%.17g"))  # exact: re-judgeable
    model = StableGraspModel.fit(demos[list(COLUMNS)].to_numpy(), n_components=n_components, seed=seed)
    model.save(out_model)
    _write_summary(out_model.parent / "README.md", judged, demos, model, seed=seed, placements=placements,
                   candidates=candidates, keep=keep)
    return judged, model


def _write_summary(path: Path, judged: pd.DataFrame, demos: pd.DataFrame, model: StableGraspModel, **settings) -> None:
    """The provenance of the committed model, regenerated with it."""
    per_object = judged.groupby("object").agg(candidates=("stable", "size"), held=("held", "sum"),
                                              stable=("stable", "sum"))
    kept = demos.groupby("object").size()
    lines = ["# The stable-grasp model", "",
             "Generated by `workbench demonstrate` (`workbench/protocol/demonstrate.py`); do not edit by hand.", "",
             "Settings: " + ", ".join(f"{k} {v}" for k, v in settings.items()) + "; placements from the "
             "`demonstration` seed domain (`workbench.core.seeds.trial_seed`), never an evaluation trial's.", "",
             f"{len(judged)} candidate grasps judged, {int(judged['held'].sum())} held, {int(judged['stable'].sum())}"
             f" stable by the measured criteria; {len(demos)} demonstrations kept "
             f"(`demonstrations.csv`), fitted by a {len(model.weights)}-component GMM (`gmm.json`).", "",
             "| object | candidates | held | stable | kept |", "|---|---|---|---|---|"]
    for obj, row in per_object.iterrows():
        lines.append(f"| {obj} | {row.candidates} | {row.held} | {row.stable} | {int(kept.get(obj, 0))} |")
    lines += ["", "Predictions (GMR):", "", "| d (mm) | alpha_o^r (rad) | opposition | thumb distal | middle distal |",
              "|---|---|---|---|---|"]
    for d in (0.03, 0.04, 0.05, 0.06, 0.07, 0.08):
        y = model.regress(np.array([d]))[0]
        lines.append(f"| {d * 1000:.0f} | " + " | ".join(f"{v:.3f}" for v in y) + " |")
    write_text_atomic(path, "\n".join(lines) + "\n")
