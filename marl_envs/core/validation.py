"""Input checks shared by the envs: every bad action or keyword gets a ValueError/TypeError that names
the agent, the value and what was expected. Nothing here uses ``assert``, which ``python -O`` removes."""

from __future__ import annotations

import math
import warnings
from collections.abc import Iterable, Mapping
from typing import Any

import numpy as np
from gymnasium import spaces


def check_step_agents(env_name: str, live_agents: list[str], actions: Any) -> None:
    """Raise if ``actions`` is not a dict with exactly one entry per live agent."""
    if (
        live_agents
        and type(actions) is dict
        and len(actions) == len(live_agents)
        and all(a in actions for a in live_agents)
    ):
        return  # the common case, checked first because it runs on every step
    if not live_agents:
        raise ValueError(
            f"{env_name}: step() called with no live agents: call reset() first "
            "(before the first episode, or after the last one ended)"
        )
    if not isinstance(actions, Mapping):
        raise TypeError(
            f"{env_name}: step() takes a dict {{agent: action}} for agents {live_agents}, got {type(actions).__name__}"
        )
    missing = [a for a in live_agents if a not in actions]
    unknown = [a for a in actions if a not in live_agents]
    if missing or unknown:
        parts = []
        if missing:
            parts.append(f"missing actions for {missing}")
        if unknown:
            parts.append(f"actions for unknown or finished agents {unknown}")
        raise ValueError(f"{env_name}: step() {' and '.join(parts)}; expected exactly the agents {live_agents}")


def discrete_action(agent: str, action: Any, n: int) -> int:
    """``action`` as a Python int in ``0..n-1``, or a clear error."""
    if type(action) is int and 0 <= action < n:
        return action  # the common case first: this runs for every agent on every step
    if isinstance(action, np.ndarray):
        if action.shape != ():
            raise ValueError(f"action for {agent!r} has shape {action.shape}; expected a scalar in 0..{n - 1}")
        action = action.item()
    if isinstance(action, bool) or not isinstance(action, int | np.integer):
        if isinstance(action, float | np.floating) and not math.isfinite(action):
            raise ValueError(f"action for {agent!r} is {action!r}; expected an integer in 0..{n - 1}")
        raise TypeError(
            f"action for {agent!r} is {action!r} of type {type(action).__name__}; expected an integer in 0..{n - 1}"
        )
    value = int(action)
    if not 0 <= value < n:
        raise ValueError(f"action for {agent!r} is {value}; expected an integer in 0..{n - 1}")
    return value


def box_action(agent: str, action: Any, space: spaces.Box) -> np.ndarray:
    """``action`` as a float64 array inside ``space``, or a clear error (nothing is clipped).

    Real numbers only: strings (``["0.3"]``), booleans and complex numbers are refused rather than
    converted, whether as arrays or inside a list.
    """
    expected = f"expected real numbers (a float array of shape {space.shape})"
    try:
        raw = np.asarray(action)
    except (TypeError, ValueError) as err:
        raise TypeError(f"action for {agent!r} is {action!r}; {expected}") from err
    if raw.dtype.kind not in "iuf" or (isinstance(action, list | tuple) and _has_non_real(action)):
        raise TypeError(f"action for {agent!r} is {action!r} ({raw.dtype}); {expected}")
    value = raw.astype(np.float64)
    if value.shape != space.shape:
        raise ValueError(
            f"action for {agent!r} has shape {value.shape} ({action!r}); expected shape {space.shape} "
            f"with values in [{_fmt(space.low)}, {_fmt(space.high)}]"
        )
    if not np.all(np.isfinite(value)):
        raise ValueError(f"action for {agent!r} is {action!r}; expected finite values (no NaN or inf)")
    if np.any(value < space.low) or np.any(value > space.high):
        raise ValueError(
            f"action for {agent!r} is {_fmt(value)}, outside the action space: expected values in "
            f"[{_fmt(space.low)}, {_fmt(space.high)}] (actions are not clipped)"
        )
    return value


def _has_non_real(values: Any) -> bool:
    """Whether a (nested) list holds a bool, str, bytes or complex that numpy would quietly convert."""
    for item in values:
        if isinstance(item, list | tuple):
            if _has_non_real(item):
                return True
        elif isinstance(item, bool | np.bool_ | str | bytes | complex | np.complexfloating):
            return True
    return False


def check_seed(env_name: str, seed: Any) -> int | None:
    """A ``reset`` seed: None or a non-negative integer (numpy integers too; booleans are not seeds)."""
    if seed is None:
        return None
    if isinstance(seed, bool | np.bool_) or not isinstance(seed, int | np.integer):
        raise TypeError(f"{env_name}: reset(seed={seed!r}): a seed is None or a non-negative integer")
    if seed < 0:
        raise ValueError(f"{env_name}: reset(seed={seed!r}): a seed is None or a non-negative integer")
    return int(seed)


def check_reset_options(env_name: str, options: Any, known: Iterable[str]) -> Mapping[str, Any]:
    """``reset`` options: None or a mapping (an empty one when None).

    Keys the env does not know are ignored with a warning, not refused: PettingZoo's own API test
    resets with an arbitrary option, so an env must accept one; the warning still catches a typo.
    """
    allowed = tuple(known)
    if options is None:
        return {}
    if not isinstance(options, Mapping):
        raise TypeError(
            f"{env_name}: reset(options={options!r}): options are None or a dict"
            + (f" with keys among {list(allowed)}" if allowed else "")
        )
    unknown = [key for key in options if key not in allowed]
    if unknown:
        what = f"it knows {list(allowed)}" if allowed else "it has none"
        warnings.warn(f"{env_name}: reset() ignores unknown option(s) {unknown} ({what})", stacklevel=3)
    return options


def _fmt(values: np.ndarray) -> str:
    flat = np.asarray(values).ravel()
    return "[" + ", ".join(f"{v:g}" for v in flat) + "]" if flat.size > 1 else f"{flat[0]:g}"


def check_positive(name: str, value: Any) -> float:
    """``value`` as a float, if it is a finite positive number."""
    number = check_number(name, value)
    if not number > 0:
        raise ValueError(f"{name} must be positive, got {value!r}")
    return number


def check_non_negative(name: str, value: Any) -> float:
    number = check_number(name, value)
    if number < 0:
        raise ValueError(f"{name} must be non-negative, got {value!r}")
    return number


def check_number(name: str, value: Any) -> float:
    if isinstance(value, bool) or not isinstance(value, int | float | np.integer | np.floating):
        raise TypeError(f"{name} must be a number, got {value!r} of type {type(value).__name__}")
    number = float(value)
    if not math.isfinite(number):
        raise ValueError(f"{name} must be finite, got {value!r}")
    return number


def check_choice(name: str, value: Any, choices: Iterable[Any]) -> Any:
    options = tuple(choices)
    if value not in options:
        raise ValueError(f"{name} must be one of {options}, got {value!r}")
    return value


def check_multiple(name: str, value: float, unit: float, unit_name: str) -> int:
    """``value / unit`` as an int, if ``value`` is a whole multiple of ``unit`` (within 1e-9)."""
    ratio = value / unit
    count = round(ratio)
    if abs(ratio - count) > 1e-9:
        raise ValueError(
            f"{name}={value!r} is not a multiple of the {unit_name} ({unit:g} s); "
            f"the nearest multiples are {math.floor(ratio) * unit:g} s and {math.ceil(ratio) * unit:g} s"
        )
    return count


def check_int(name: str, value: Any, low: int, high: int) -> int:
    """``value`` as an int, if it is an integer (not a bool) in ``[low, high]``."""
    if isinstance(value, bool) or not isinstance(value, int | np.integer) or not low <= value <= high:
        raise ValueError(f"{name} must be an integer in [{low}, {high}], got {value!r}")
    return int(value)


def check_count(name: str, value: Any) -> int:
    """``value`` as an int, if it is a positive integer (not a bool)."""
    if isinstance(value, bool) or not isinstance(value, int | np.integer) or value < 1:
        raise ValueError(f"{name} must be a positive integer, got {value!r}")
    return int(value)


def check_pair(name: str, value: Any) -> tuple[float, float]:
    """``value`` as two floats, if it is a tuple or list of two finite numbers."""
    if not isinstance(value, tuple | list) or len(value) != 2:
        raise ValueError(f"{name} must be a pair of numbers, got {value!r}")
    return check_number(f"{name}[0]", value[0]), check_number(f"{name}[1]", value[1])


def check_range(name: str, value: Any) -> tuple[float, float]:
    """``value`` as ``(low, high)``, if it is a pair of finite numbers with ``low <= high``."""
    low, high = check_pair(name, value)
    if low > high:
        raise ValueError(f"{name} must be (low, high) with low <= high, got {value!r}")
    return low, high


def check_positive_triple(name: str, value: Any, meaning: str) -> tuple[float, float, float]:
    """``value`` as three positive floats; ``meaning`` describes them in the error, e.g. ``"(x m, y m, z s)"``."""
    if not isinstance(value, tuple | list) or len(value) != 3:
        raise ValueError(f"{name} must be {meaning}, got {value!r}")
    first, second, third = (check_positive(f"{name}[{i}]", v) for i, v in enumerate(value))
    return first, second, third
