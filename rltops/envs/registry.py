"""Finding the environment a domain names in its ``environment`` line.

Every environment is named by a string entry point, ``"module:factory"``,
imported only when a domain first asks for it, as Gymnasium registers its
environments: the built-in ones are listed in rltops's own ``pyproject.toml``
under the ``rltops.environments`` entry-point group (and in
:data:`BUILTIN_ENVIRONMENTS`, for a source tree run without installing), and
other packages add theirs to the same group, e.g. in their ``pyproject.toml``::

    [project.entry-points."rltops.environments"]
    myworld = "mypkg.world:make"

A factory takes ``(binding, domain)`` and returns an ``Env``: ``binding`` is
the domain's :class:`~rltops.model.Environment` (name, parameters, span).
Nothing here imports an environment's module, so no environment (nor
Gymnasium, nor PyBullet) is loaded before it is used.
"""

from __future__ import annotations

import importlib
import importlib.util
import inspect
from collections.abc import Callable
from importlib import metadata
from typing import Any, cast

from rltops.envs.base import Env
from rltops.envs.binding import binding_error
from rltops.errors import UsageError
from rltops.model import Domain

__all__ = [
    "BUILTIN_ENVIRONMENTS",
    "ENTRY_POINT_GROUP",
    "REQUIRES",
    "EnvironmentFactory",
    "available_environments",
    "binding_error",
    "environment_factory",
    "make_environment",
    "register_environment",
    "unregister_environment",
]

ENTRY_POINT_GROUP = "rltops.environments"

BUILTIN_ENVIRONMENTS: dict[str, str] = {
    "gridworld": "rltops.envs.gridworld:from_binding",
    "hexapod": "rltops.envs.hexapod.env:from_binding",
    "gymnasium": "rltops.gym.environment:from_binding",
    "mountain_car": "rltops.envs.mountain_car:from_binding",
}
"""The built-in environments' entry points (also in pyproject.toml's entry-point group)."""

REQUIRES: dict[str, tuple[str, str]] = {
    "hexapod": ("pybullet", "pip install 'rltops[hexapod]'"),
    "gymnasium": ("gymnasium", "pip install 'rltops[gym]'"),
}
"""Built-in environments that need an extra: the module it provides, and the install command."""

EnvironmentFactory = Callable[..., Env[Any]]
"""``factory(binding, domain, **runtime)``: a world from its environment line (and run options)."""

_FACTORIES: dict[str, EnvironmentFactory] = {}


def register_environment(name: str, factory: EnvironmentFactory, *, replace: bool = False) -> None:
    """Make ``environment NAME(...)`` build its world with ``factory``."""
    if name in _FACTORIES and not replace:
        raise UsageError(f"environment {name!r} is already registered")
    _FACTORIES[name] = factory


def unregister_environment(name: str) -> None:
    """Forget a registration (tests, plugins being reloaded)."""
    _FACTORIES.pop(name, None)


def _entry_points() -> list[metadata.EntryPoint]:
    return list(metadata.entry_points(group=ENTRY_POINT_GROUP))


def available_environments() -> tuple[str, ...]:
    """Registered names, the built-in ones and names offered by installed packages."""
    names = set(_FACTORIES) | set(BUILTIN_ENVIRONMENTS) | {ep.name for ep in _entry_points()}
    return tuple(sorted(names))


def _entry_point_value(name: str) -> str | None:
    """``"module:factory"`` for ``name``: an installed entry point, else a built-in one."""
    for ep in _entry_points():
        if ep.name == name:
            return str(ep.value)
    return BUILTIN_ENVIRONMENTS.get(name)


def _load(name: str, value: str) -> EnvironmentFactory:
    """Import ``module:factory`` (an extra the world needs is checked first, with its hint)."""
    needs = REQUIRES.get(name)
    if needs is not None and importlib.util.find_spec(needs[0]) is None:
        raise UsageError(f"environment {name} needs {needs[0]}: {needs[1]}")
    try:
        loaded: Any = metadata.EntryPoint(name, value, ENTRY_POINT_GROUP).load()
    except Exception as exc:
        raise UsageError(
            f"environment {name!r} from entry point {value!r} "
            f"({ENTRY_POINT_GROUP}) failed to load: {type(exc).__name__}: {exc}"
        ) from exc
    if not callable(loaded):
        raise UsageError(f"entry point {value!r} for environment {name!r} is not callable")
    return cast(EnvironmentFactory, loaded)


def environment_factory(name: str) -> EnvironmentFactory | None:
    """The factory for ``name``: a registered one first, then its entry point (imported now)."""
    factory = _FACTORIES.get(name)
    if factory is not None:
        return factory
    value = _entry_point_value(name)
    if value is None:
        return None
    factory = _load(name, value)
    _FACTORIES[name] = factory
    return factory


def make_environment(domain: Domain, **runtime: Any) -> Env[Any]:
    """Build the domain's environment and check it can evaluate every dynamic predicate.

    ``runtime``: options of this run rather than of the domain (the hexapod's
    ``gui``, ``markers``), passed to the factory; a factory that takes none is
    an error naming them.
    """
    binding = domain.environment
    if binding is None:
        raise UsageError(
            f"domain {domain.name!r} has no environment line, so it cannot be executed "
            '(add e.g. environment gridworld(layout = "five_rooms"))'
        )
    try:
        factory = environment_factory(binding.name)
    except UsageError as exc:
        raise binding_error(binding, str(exc)) from None
    if factory is None:
        known = ", ".join(available_environments()) or "none"
        raise binding_error(binding, f"unknown environment {binding.name!r} (known: {known})")
    if runtime:
        try:  # asked of the factory's signature, not read off a TypeError raised inside it
            inspect.signature(factory).bind(binding, domain, **runtime)
        except TypeError:
            names = ", ".join(sorted(runtime))
            raise binding_error(
                binding, f"environment {binding.name} takes no run-time option {names}"
            ) from None
    env = factory(binding, domain, **runtime)
    dynamic = [p.name for p in domain.predicates if not p.static]
    missing = [name for name in dynamic if name not in env.predicates]
    if missing:
        can = ", ".join(sorted(env.predicates)) or "nothing"
        names = ", ".join(missing)
        several = len(missing) > 1
        raise binding_error(
            binding,
            f"environment {binding.name!r} cannot evaluate predicate{'s' if several else ''} "
            f"{names} (it evaluates: {can}); declare {'them' if several else 'it'} static "
            "with facts, or use an environment that senses "
            f"{'them' if several else 'it'}",
        )
    return env
