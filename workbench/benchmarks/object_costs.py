"""The physics cost of every object of the default `workbench reproduce`: stepSimulation time per simulated second
over whole trials, by object and condition, and the stepSimulation time of the whole reproduce projected from it
with each object weighted as the reproduce weighs it."""

from __future__ import annotations

import inspect
from dataclasses import dataclass
from typing import Sequence

#: The object every other object's cost is compared with.
REFERENCE_OBJECT = "tennis_ball"


@dataclass(frozen=True)
class ReproduceCollection:
    """What the default `workbench reproduce` collects (read from `workbench.learning.reproduce.reproduce`'s
    defaults and the built-in catalog, so it cannot drift from them).

    Attributes:
        objects: catalog keys of its objects ("all" of the built-in catalog).
        trials_per_object: trials per object and condition.
        conditions: the conditions, each run on every trial.
        seed: the collection seed (trial seeds derive from it: `workbench.core.seeds.trial_seed`).
    """

    objects: tuple[str, ...]
    trials_per_object: int
    conditions: tuple[str, ...]
    seed: int

    @property
    def n_trials(self) -> int:
        """Trials of the whole collection (objects x trials per object x conditions)."""
        return len(self.objects) * self.trials_per_object * len(self.conditions)


def default_reproduce() -> ReproduceCollection:
    """The default `workbench reproduce` collection: every object of the built-in catalog, the function's default
    trials and seed, both conditions (`reproduce` collects `"all"` of the catalog it is given, None here)."""
    from workbench.learning.reproduce import reproduce
    from workbench.objects.catalog import load_catalog
    from workbench.protocol.results import CONDITIONS

    defaults = inspect.signature(reproduce).parameters
    keys = tuple(spec.key for spec in load_catalog().select("all"))
    return ReproduceCollection(objects=keys, trials_per_object=int(defaults["trials"].default),
                               conditions=tuple(CONDITIONS), seed=int(defaults["seed"].default))


def bench_object_costs(objects: Sequence[str], *, trials_per_object: int = 1,
                       collection: ReproduceCollection | None = None) -> dict:
    """Whole default trials of each object under each condition, in one reused environment, with the seeds of the
    reproduce's first `trials_per_object` trials; stepSimulation's wall time is the world's step wrapper's
    (`TrialResult.step_time_s`, the whole trial's).

    Args:
        objects: the objects measured (the reference object is added when missing).
        trials_per_object: trials per object and condition (>= 1).
        collection: the reproduce whose seeds and weights are used (None: `default_reproduce()`).

    Returns:
        objects (object -> {condition -> {step_ms_per_sim_s, step_s_per_trial, wall_s_per_trial, sim_s_per_trial},
        and "both" over the two conditions}, plus `ratio` to the reference object's "both" cost), trials_per_object,
        conditions, and the projection of the reproduce's stepSimulation: step_s_per_trial and wall_s_per_trial (the
        reproduce's mean per trial, each measured object weighted by its trials x conditions in the reproduce, those
        not measured taking the measured mean), measured_objects (of the reproduce's), reproduce (the collection).

    Raises:
        ConfigError: trials_per_object < 1.
    """
    from workbench.core.errors import ConfigError
    from workbench.core.seeds import trial_seed
    from workbench.protocol.trial import run_trial
    from workbench.sim.env import HandEnv

    if trials_per_object < 1:
        raise ConfigError.out_of_range("trials_per_object", trials_per_object, "an integer >= 1")
    collection = collection or default_reproduce()
    keys = list(dict.fromkeys(objects))
    if REFERENCE_OBJECT not in keys:
        keys.append(REFERENCE_OBJECT)
    totals: dict[str, dict[str, dict[str, float]]] = {}
    with HandEnv() as env:
        for key in keys:
            totals[key] = {}
            for condition in collection.conditions:
                t = totals[key][condition] = {"step_s": 0.0, "wall_s": 0.0, "sim_s": 0.0, "n": 0}
                for k in range(trials_per_object):
                    r = run_trial(key, condition, trial_seed(collection.seed, key, k), env=env)
                    t["step_s"] += r.step_time_s
                    t["wall_s"] += r.wall_time_s
                    t["sim_s"] += r.sim_time_s
                    t["n"] += 1
    out: dict[str, dict] = {}
    for key, by_condition in totals.items():
        both = {name: sum(t[name] for t in by_condition.values()) for name in ("step_s", "wall_s", "sim_s", "n")}
        out[key] = {name: _figures(t) for name, t in (*by_condition.items(), ("both", both))}
    reference = out[REFERENCE_OBJECT]["both"]["step_ms_per_sim_s"]
    for row in out.values():
        row["ratio"] = row["both"]["step_ms_per_sim_s"] / reference
    # the reproduce runs the same trials per object and condition for every object: its mean per trial weighs each
    # object's both-condition mean equally; objects it has that were not measured take the measured ones' mean
    measured = [key for key in collection.objects if key in out]
    if not measured:
        raise ConfigError(f"none of the measured objects ({', '.join(keys)}) is an object of the default reproduce "
                          f"({', '.join(collection.objects)})")

    def reproduce_mean(name: str) -> float:
        return sum(out[key]["both"][name] for key in measured) / len(measured)

    return {"objects": out, "trials_per_object": trials_per_object, "conditions": collection.conditions,
            "step_s_per_trial": reproduce_mean("step_s_per_trial"),
            "wall_s_per_trial": reproduce_mean("wall_s_per_trial"), "measured_objects": len(measured),
            "reproduce": collection}


def _figures(t: dict[str, float]) -> dict[str, float]:
    return {"step_ms_per_sim_s": 1e3 * t["step_s"] / t["sim_s"], "step_s_per_trial": t["step_s"] / t["n"],
            "wall_s_per_trial": t["wall_s"] / t["n"], "sim_s_per_trial": t["sim_s"] / t["n"]}
