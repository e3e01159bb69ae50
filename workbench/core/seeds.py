"""Seeds: the one place that says what a seed is and how the workbench derives the seeds it draws from.

Every random draw of a trial, a collection or an evaluation flows from a seed given by the user; the functions
here turn one seed into the independent streams the parts need, so that the same seed gives the same numbers,
serial or parallel. `DEVELOPMENT_SEEDS` lists every seed development has looked at (with the reason), so that a
held-out check (`workbench replicate`, from `REPLICATE_SEED_BASE`) draws from none of them.
"""

from __future__ import annotations

import operator
import zlib
from dataclasses import dataclass
from typing import Any

import numpy as np

from workbench.core.errors import ConfigError

#: Seeds are whole numbers in [0, MAX_SEED]: the range of a dataset's trial seeds (`trial_seed`
#: draws one 32-bit word) and of scikit-learn's `random_state`, so every seed the workbench takes can be replayed.
MAX_SEED = 2**32 - 1


def check_seed(value: Any, name: str = "seed") -> int:
    """A seed as an int, or a ConfigError naming `name` and the valid range.

    Args:
        value: the seed (an int; booleans and floats are refused).
        name: the setting's name in the error message ("seed", "--seed", ...).

    Returns:
        The seed, an int in [0, MAX_SEED].

    Raises:
        ConfigError: not a whole number, negative, or above MAX_SEED.
    """
    expected = f"a whole number in [0, {MAX_SEED}] (2^32 - 1)"
    try:
        if isinstance(value, bool):
            raise TypeError
        number = operator.index(value)
    except TypeError:
        raise ConfigError.out_of_range(name, value, expected) from None
    if not 0 <= number <= MAX_SEED:
        raise ConfigError.out_of_range(name, value, expected)
    return int(number)


#: The seed domains of `trial_seed`: evaluation trials (`workbench.data.dataset.collect`) and stable-grasp
#: demonstrations (`workbench.protocol.demonstrate`). The domain is an input of the derivation, so the two never
#: share a seed stream (the model is never fitted on the placements of the trials it is evaluated on).
SEED_DOMAINS: tuple[str, ...] = ("evaluation", "demonstration")


def check_int_at_least(name: str, value: Any, minimum: int = 0) -> int:
    """An int >= `minimum`, or a ConfigError naming `name` and the bound.

    Args:
        name: the setting's name in the error message ("trials", "trial_index", ...).
        value: the candidate (an int; booleans and floats are refused).
        minimum: the smallest valid value.

    Returns:
        The value, an int.

    Raises:
        ConfigError: not a whole number, or below `minimum`.
    """
    try:
        if isinstance(value, bool):
            raise TypeError
        number = operator.index(value)
    except TypeError:
        raise ConfigError.out_of_range(name, value, f"an integer >= {minimum}") from None
    if number < minimum:
        raise ConfigError.out_of_range(name, value, f"an integer >= {minimum}")
    return number


def trial_seed(seed: int, object_key: str, trial_index: int, *, domain: str = "evaluation") -> int:
    """The seed of trial `trial_index` of `object_key` in a collection seeded with `seed`.

    numpy `SeedSequence([seed, crc32(domain), crc32(object_key), trial_index])` drawn to one 32-bit word. The
    domain and the object enter through `zlib.crc32` of their UTF-8 text, which is stable across processes and
    Python versions (unlike `hash()`); the domain word is never 0, so the entropy lists of the two domains differ
    in a word SeedSequence mixes (it pads short lists with zeros). The condition is deliberately not an input:
    both conditions of a trial share its seed and so its operator placement.

    Args:
        seed: the collection's seed (>= 0).
        object_key: the object's catalog key.
        trial_index: the trial's index for that object (>= 0).
        domain: "evaluation" (dataset trials) or "demonstration" (stable-grasp demonstrations).

    Returns:
        The trial's seed, an integer in [0, 2**32).

    Raises:
        ConfigError: a seed outside [0, 2^32 - 1], a negative trial index, or an unknown domain.
    """
    seed = check_seed(seed)
    trial_index = check_int_at_least("trial_index", trial_index)
    if domain not in SEED_DOMAINS:
        raise ConfigError.out_of_range("domain", domain, f"one of {', '.join(SEED_DOMAINS)}")
    entropy = [seed, zlib.crc32(domain.encode("utf-8")), zlib.crc32(str(object_key).encode("utf-8")), trial_index]
    return int(np.random.SeedSequence(entropy).generate_state(1, dtype=np.uint32)[0])


#: The fingertips an episode's seed gives a sensing stream and a viewing stream each (`episode_streams`), in the
#: environment's fingertip order (thumb, index, middle, ring, little).
EPISODE_FINGERTIPS = 5


@dataclass(frozen=True)
class EpisodeStreams:
    """The independent generators one episode draws from (`episode_streams`).

    Attributes:
        placement: the operator's placement (child 0 of the seed's `SeedSequence`).
        sensing: each fingertip's sensor noise for the reads the robot decides on (children 1-5), a tuple of
            EPISODE_FINGERTIPS generators in fingertip order.
        encoders: the encoders' noise (child 6).
        viewing: each fingertip's noise for reads made only for a recording or a viewer (children 7-11), so that
            watching an episode never changes its draws; fingertip order.
    """

    placement: np.random.Generator
    sensing: tuple[np.random.Generator, ...]
    encoders: np.random.Generator
    viewing: tuple[np.random.Generator, ...]


def episode_streams(seed: int) -> EpisodeStreams:
    """The generators of the episode `HandEnv.reset(seed=seed)` runs: one seed, independent streams.

    numpy `SeedSequence(seed).spawn(12)`, one `default_rng` per child. Children are appended, never reordered:
    spawn(n) begins with the children of spawn(m < n), so a stream added later leaves the others' draws as
    they were.

    Args:
        seed: the episode's seed (`check_seed`).

    Returns:
        The episode's streams.

    Raises:
        ConfigError: a seed outside [0, 2^32 - 1].
    """
    seqs = np.random.SeedSequence(check_seed(seed)).spawn(2 + 2 * EPISODE_FINGERTIPS)
    n = EPISODE_FINGERTIPS
    return EpisodeStreams(placement=np.random.default_rng(seqs[0]),
                          sensing=tuple(np.random.default_rng(s) for s in seqs[1:1 + n]),
                          encoders=np.random.default_rng(seqs[1 + n]),
                          viewing=tuple(np.random.default_rng(s) for s in seqs[2 + n:2 + 2 * n]))


# ------------------------------------------------------------------------------------------- development seeds


@dataclass(frozen=True)
class SeedUse:
    """Seeds the workbench's development has already looked at, and why.

    Attributes:
        seeds: the seeds (collection seeds unless `domain` says otherwise).
        reason: who used them, for what.
        domain: "evaluation" (collection or episode seeds of evaluation trials) or "demonstration" (the
            stable-grasp demonstrations' collection seed, `trial_seed(..., domain="demonstration")`).
    """

    seeds: range
    reason: str
    domain: str = "evaluation"


#: Every seed used in development: results seen on these can have steered a choice, so a held-out check
#: (`workbench replicate`) must draw from none of them. Episode seeds (`HandEnv.reset(seed=...)`) and collection
#: seeds are listed together: a replicate refuses both.
DEVELOPMENT_SEEDS: tuple[SeedUse, ...] = (
    SeedUse(range(0, 1), "the development seed of every collection: the default of collect, reproduce, ablate and "
                         "the evaluation's splits; every documented figure of docs/results comes from it"),
    SeedUse(range(0, 1), "the stable-grasp demonstrations of the committed model (data/stable_grasp/README.md: "
                         "seed 0, 3 placements per object; workbench.protocol.demonstrate)", "demonstration"),
    SeedUse(range(0, 10), "the tests' seeds that pin outcomes (seed=0..9 in tests/: collections, trials, fits, "
                          "the fingerprints' collections in tests/data)"),
    SeedUse(range(0, 200), "the tests' episode seeds looped over (tests/test_holding.py, tests/test_tactile.py: "
                           "range(200))"),
    SeedUse(range(100, 121), "the synthetic rows' seeds 100 + trial (tests/conftest.py, tests/test_analysis.py)"),
    SeedUse(range(123, 124), "the bench's collection (workbench.benchmarks.trials)"),
    SeedUse(range(1000, 1001), "the alpha_o oscillation probe (docs/method.md)"),
    SeedUse(range(4241, 4242), "the held-out check of a physics change (the lead, 2026-12-21)"),
    SeedUse(range(6007, 6008), "the held-out reproduce, run once (docs/explanation/reproduces.md)"),
)

#: The default first seed of `workbench replicate`'s collections (base, base + 1, ...): held out, far from every
#: development seed, never run before a replicate.
REPLICATE_SEED_BASE = 1_000_000


def development_uses(seeds: Any, *, domain: str = "evaluation") -> list[tuple[int, str]]:
    """The development uses of some seeds.

    Args:
        seeds: an iterable of seeds (e.g. a replicate's `range(base, base + K)`).
        domain: the seed domain they will be used in ("evaluation" or "demonstration").

    Returns:
        [(seed, reason)] for every seed of `seeds` that `DEVELOPMENT_SEEDS` lists in that domain, in order.

    Raises:
        ConfigError: an unknown domain.
    """
    if domain not in SEED_DOMAINS:
        raise ConfigError.out_of_range("domain", domain, f"one of {', '.join(SEED_DOMAINS)}")
    out = []
    for seed in seeds:
        out += [(int(seed), use.reason) for use in DEVELOPMENT_SEEDS if use.domain == domain and seed in use.seeds]
    return out
