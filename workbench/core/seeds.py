"""Seeds: the one place that says what a seed is and how the workbench derives the seeds it draws from.

Every random draw of a trial, a collection or an evaluation flows from a seed given by the user; the functions
here turn one seed into the independent streams the parts need, so that the same seed gives the same numbers,
serial or parallel.
"""

from __future__ import annotations

import operator
from typing import Any

from workbench.core.errors import ConfigError

#: Seeds are whole numbers in [0, MAX_SEED]: the range of a dataset's trial seeds (`workbench.data.dataset.trial_seed`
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
