"""The trial function: what a collection, an ablation and the web UI's worker call to run one trial.

`workbench.protocol.trial.run_trial` is the trial function; tests and plug-ins pass their own. It travels as a
callable; only where a process boundary needs a name (`workbench collect --trial-fn`, `workbench serve
--trial-fn`) is it named "package.module:function", and `load_trial_fn` is the one place that imports it.

- `TrialFunction`: the contract of a collection (`workbench.data.dataset.collect`, `workbench.data.backends`).
- `StreamingTrialFunction`: the contract of the web UI's worker (`workbench.web.trial_worker`), which is called back on
  every control tick with a `workbench.protocol.series.Tick`.

A dataset's manifest records its trial function by name; the names of trial functions that have since moved resolve
through `MOVED_TRIAL_FNS`, so that older datasets still resume (`canonical_trial_fn_name`).
"""

from __future__ import annotations

import importlib
import inspect
from collections.abc import Callable
from typing import TYPE_CHECKING, Any, Literal, Protocol

from workbench.core.errors import ConfigError

if TYPE_CHECKING:
    from workbench.protocol.results import TrialResult
    from workbench.protocol.series import Tick


class TrialFunction(Protocol):
    """Runs one trial and returns its result; every random draw flows from `seed`.

    A failed trial (dropped, no contact) is a result with that status; bad arguments raise `WorkbenchError`.
    """

    def __call__(self, object_key: str, condition: str, seed: int, *, config: Any = None,
                 record_series: bool = False) -> TrialResult: ...


#: Called on every control tick with the tick: its time, phase and series row, the phases ended and the features
#: read so far, the hand's and the object's poses.
OnTick = Callable[["Tick"], None]


class StreamingTrialFunction(Protocol):
    """A trial function that calls `on_tick(tick)` on every control tick (the web UI's worker)."""

    def __call__(self, object_key: str, condition: str, seed: int, *, config: Any = None,
                 on_tick: OnTick | None = None) -> TrialResult: ...


#: Trial functions that moved: the name an older manifest records -> the name of the same function now.
MOVED_TRIAL_FNS: dict[str, str] = {
    "workbench.protocol:run_trial": "workbench.protocol.trial:run_trial",
}


def canonical_trial_fn_name(name: str) -> str:
    """The current name of the trial function a manifest recorded as `name` (`MOVED_TRIAL_FNS`), else `name`."""
    return MOVED_TRIAL_FNS.get(name, name)


#: The keyword arguments each contract passes, beside (object_key, condition, seed).
_KEYWORDS: dict[str, tuple[str, ...]] = {"collect": ("config", "record_series"), "stream": ("config", "on_tick")}


def check_trial_fn(fn: Any, *, contract: Literal["collect", "stream"] = "collect", name: str | None = None) -> Any:
    """Check that `fn` can be called as the contract calls it.

    Args:
        fn: the candidate.
        contract: "collect" (`TrialFunction`) or "stream" (`StreamingTrialFunction`).
        name: how to name it in the error (default: `trial_fn_name(fn)`).

    Returns:
        `fn`.

    Raises:
        ConfigError: not callable, or its signature does not take the contract's arguments.
    """
    if not callable(fn):
        raise ConfigError(f"invalid setting trial_fn={fn!r}; expected a callable or 'module:function'")
    label = name or trial_fn_name(fn)
    try:
        signature = inspect.signature(fn)
    except (TypeError, ValueError):
        return fn  # a builtin or extension callable without a signature: the call itself will tell
    try:
        signature.bind("object", "condition", 0, **{k: None for k in _KEYWORDS[contract]})
    except TypeError as exc:
        keywords = ", ".join(f"{k}=..." for k in _KEYWORDS[contract])
        raise ConfigError(f"invalid setting trial_fn={label!r}: it cannot be called as "
                          f"fn(object_key, condition, seed, *, {keywords}) ({exc})") from None
    return fn


def load_trial_fn(spec: str, *, contract: Literal["collect", "stream"] = "collect") -> Any:
    """Import a trial function named "package.module:function" and check it against its contract.

    A name in `MOVED_TRIAL_FNS` (what an older manifest records) imports the function under its current name.

    Args:
        spec: module and attribute, separated by a colon (the attribute may be dotted).
        contract: see `check_trial_fn`.

    Returns:
        The callable.

    Raises:
        ConfigError: malformed spec, module not importable, attribute missing, not callable or with the wrong
            signature.
    """
    module_name, sep, attr = canonical_trial_fn_name(str(spec)).partition(":")
    if not sep or not module_name or not attr:
        raise ConfigError.out_of_range("trial_fn", spec, "'package.module:function'")
    try:
        module = importlib.import_module(module_name)
    except ImportError as exc:
        raise ConfigError(f"invalid setting trial_fn={spec!r}: cannot import {module_name!r} ({exc})") from None
    fn: Any = module
    for part in attr.split("."):
        fn = getattr(fn, part, None)
    if not callable(fn):
        raise ConfigError(f"invalid setting trial_fn={spec!r}: {module_name!r} has no callable {attr!r}")
    return check_trial_fn(fn, contract=contract, name=spec)


def trial_fn_name(fn: Any) -> str:
    """"module:qualname" of a trial function (what a dataset's manifest records); a "<" in it (a lambda, a
    local function) means another process cannot import it."""
    return f"{getattr(fn, '__module__', '?')}:{getattr(fn, '__qualname__', repr(fn))}"
