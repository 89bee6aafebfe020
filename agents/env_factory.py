"""Building an env from a config's ``env.id``: a marl_envs name, a PettingZoo registry id or ``module:callable``."""

from __future__ import annotations

import importlib
import inspect
import typing
from collections.abc import Callable, Mapping
from typing import Any


def make_env(env_id: str, kwargs: Mapping[str, Any] | None = None) -> Any:
    """A ParallelEnv from a marl_envs name (``reach_circle``), a PettingZoo registry id or ``module:callable``.

    Which ids a config may name is decided when it is loaded (:func:`agents.config.check_env_trust`);
    this builds the env. Errors name what is wrong: an unknown id lists the known ones, a
    ``module:callable`` that cannot be imported, is not callable or returns something other than a
    ParallelEnv is named, a keyword the env does not take is listed with the ones it does
    (``env.kwargs.latncy: ...``), and the env's own ValueError or TypeError for a value comes through with
    ``env.kwargs:`` in front.
    """
    kwargs = dict(kwargs or {})
    factory, label = _env_factory(env_id)
    if factory is None:  # a PettingZoo registry id: pettingzoo.make resolves and builds it
        import pettingzoo

        def factory(**kw: Any) -> Any:
            return pettingzoo.make("parallel", env_id, **kw)

    else:
        accepted = _accepted_arguments(factory)
        unknown = [key for key in kwargs if accepted is not None and key not in accepted]
        if unknown:
            raise TypeError(
                f"env.kwargs.{unknown[0]}: {label} takes no argument {unknown[0]!r}; "
                f"expected one of {sorted(accepted or ())}"
            )
    try:
        env = factory(**kwargs)
    except ValueError as err:  # the env's own check of a value: say which config key it came from
        raise ValueError(f"env.kwargs: {label}: {err}") from err
    except TypeError as err:
        raise TypeError(f"env.kwargs: {label}: {err}") from err
    if not _is_parallel_env(env):
        raise TypeError(
            f"env {env_id!r}: {label} returned {type(env).__name__}, not a PettingZoo ParallelEnv (an object with "
            "possible_agents, reset, step, observation_space and action_space)"
        )
    return env


def _env_factory(env_id: str) -> tuple[Callable[..., Any] | None, str]:
    """The callable that builds ``env_id`` and a name for it in errors; None for a PettingZoo registry id."""
    import pettingzoo

    import marl_envs
    from marl_envs.registration import find_env

    if ":" in env_id:
        module_name, _, attr = env_id.partition(":")
        if not module_name or not attr:
            raise ValueError(f"env {env_id!r}: expected module:callable, e.g. mypkg.envs:parallel_env")
        try:
            module = importlib.import_module(module_name)
        except ImportError as err:
            raise ValueError(f"env {env_id!r}: cannot import module {module_name!r}: {err}") from err
        factory = getattr(module, attr, None)
        if factory is None:
            raise ValueError(f"env {env_id!r}: module {module_name!r} has no {attr!r}")
        if not callable(factory):
            raise TypeError(
                f"env {env_id!r}: {module_name}.{attr} is a {type(factory).__name__}, not a callable returning a "
                "PettingZoo ParallelEnv"
            )
        return factory, env_id
    try:
        entry = find_env(env_id)
    except ValueError:
        entry = None
    if entry is not None:
        return importlib.import_module(entry.module).parallel_env, entry.name
    if env_id in pettingzoo.parallel_registry:
        return None, env_id
    known = ", ".join(e.name for e in marl_envs.ENVS)
    raise ValueError(
        f"unknown env {env_id!r}: expected a marl_envs env ({known}), a PettingZoo parallel registry id, "
        "or module:callable"
    )


def _accepted_arguments(factory: Callable[..., Any]) -> set[str] | None:
    """The keyword arguments ``factory`` takes, or None where its signature does not say.

    A ``def parallel_env(**kwargs) -> SomeEnv`` (the PettingZoo convention) passes everything on to the
    class its return annotation names, so that class's constructor says.
    """
    for target in (factory, _returned_class(factory)):
        if target is None:
            return None
        try:
            signature = inspect.signature(target)
        except (TypeError, ValueError):  # builtins and C callables may have none
            return None
        params = signature.parameters.values()
        if not any(p.kind is inspect.Parameter.VAR_KEYWORD for p in params):
            kinds = (inspect.Parameter.POSITIONAL_OR_KEYWORD, inspect.Parameter.KEYWORD_ONLY)
            return {p.name for p in params if p.kind in kinds}
    return None


def _returned_class(factory: Callable[..., Any]) -> type | None:
    try:
        returned = typing.get_type_hints(factory).get("return")
    except Exception:  # an annotation that does not resolve: no answer, not an error
        return None
    return returned if isinstance(returned, type) else None


def _is_parallel_env(env: Any) -> bool:
    from pettingzoo import ParallelEnv

    if isinstance(env, ParallelEnv):
        return True
    # Duck-typed envs (PettingZoo's API is a protocol; not every wrapper subclasses ParallelEnv).
    return hasattr(env, "possible_agents") and all(
        callable(getattr(env, name, None)) for name in ("reset", "step", "observation_space", "action_space")
    )
