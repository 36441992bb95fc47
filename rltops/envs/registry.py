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
import keyword
import types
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
    "load_plugin",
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
    "minigrid": "rltops.gym.minigrid:from_binding",
}
"""The built-in environments' entry points (also in pyproject.toml's entry-point group)."""

REQUIRES: dict[str, tuple[str, str]] = {
    "hexapod": ("pybullet", "pip install 'rltops[hexapod]'"),
    "gymnasium": ("gymnasium", "pip install 'rltops[gym]'"),
    "minigrid": ("minigrid", "pip install 'rltops[minigrid]'"),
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


def load_plugin(spec: str, what: str) -> Callable[..., Any]:
    """The callable a ``"module:name"`` string names (an environment's entry point, a
    labeller), by the one rule every plug-in string follows: ``name`` is a plain public name
    (no dotted walk into another module, no ``_private`` or dunder name) *defined* in
    ``module`` itself or one of its submodules (its ``__module__`` says so: a package may
    re-export its own submodules' functions, never another package's or a builtin), and it is
    a callable, not a module.  ``what`` quotes where the string was written; every refusal
    is a one-line :class:`~rltops.errors.UsageError` (an import that fails raises as it is)."""
    module_name, sep, attr = spec.partition(":")
    module_name, attr = module_name.strip(), attr.strip()
    attr = attr.partition("[")[0].strip()  # an entry point's [extras]
    if not sep or not module_name or not attr:
        raise UsageError(f"{what}: {spec!r} is not of the form 'package.module:function'")
    if not attr.isidentifier() or keyword.iskeyword(attr) or attr.startswith("_"):
        raise UsageError(
            f"{what}: {attr!r} is not a plain public name of {module_name} (no dots, no "
            "leading _: a callable defined in that module itself)"
        )
    module = importlib.import_module(module_name)  # its failure is the caller's to word
    if attr not in vars(module):  # never a module's __getattr__, never a builtin
        raise UsageError(f"{what}: {module_name} has no {attr!r}")
    obj = vars(module)[attr]
    if isinstance(obj, types.ModuleType):
        raise UsageError(f"{what}: {module_name}.{attr} is a module, not a function")
    if not callable(obj):
        raise UsageError(f"{what}: {module_name}.{attr} is not callable")
    owner = getattr(obj, "__module__", None)
    names = {module_name, module.__name__}  # os.path is posixpath
    if not isinstance(owner, str) or not any(
        owner == name or owner.startswith(name + ".") for name in names
    ):
        raise UsageError(
            f"{what}: {module_name}.{attr} is not defined in {module_name} (it comes from "
            f"{owner or 'nowhere known'}): only a callable defined in the named module is used"
        )
    return cast(Callable[..., Any], obj)


def _load(name: str, value: str) -> EnvironmentFactory:
    """Import ``module:factory`` (an extra the world needs is checked first, with its hint)."""
    needs = REQUIRES.get(name)
    if needs is not None and importlib.util.find_spec(needs[0]) is None:
        raise UsageError(f"environment {name} needs {needs[0]}: {needs[1]}")
    what = f"environment {name!r} from entry point {value!r} ({ENTRY_POINT_GROUP})"
    try:
        return cast(EnvironmentFactory, load_plugin(value, what))
    except UsageError:
        raise
    except Exception as exc:  # the module itself failed to import
        raise UsageError(f"{what} failed to load: {type(exc).__name__}: {exc}") from exc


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
