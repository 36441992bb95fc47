"""Files shipped inside the package: the domains and experiment definitions of the repository.

In a source checkout ``rltops/shipped/domains`` and ``rltops/shipped/experiments``
are links to the top-level ``domains/`` and ``experiments/`` folders; a wheel
holds copies.  Either way the shipped definitions are found without a checkout,
and an experiment's ``domain = "../domains/…"`` resolves beside it.
"""

from __future__ import annotations

import tomllib
from pathlib import Path

from rltops.errors import UsageError

__all__ = [
    "SHIPPED",
    "shipped_domain",
    "shipped_domains",
    "shipped_experiment",
    "shipped_experiments",
    "shipped_sweep",
    "shipped_sweeps",
]

SHIPPED = Path(__file__).parent / "shipped"
"""The folder holding ``domains/`` and ``experiments/``."""


def shipped_domains() -> list[str]:
    """Names of the shipped ``.tops`` domains (``five_rooms``, ``hexapod``, …)."""
    return sorted(p.stem for p in (SHIPPED / "domains").glob("*.tops"))


def shipped_experiments() -> list[str]:
    """Names of the shipped experiment definitions (``paper``, ``hexapod``, …), not the sweeps
    beside them (:func:`shipped_sweeps`): what ``rltops experiment NAME`` runs."""
    return sorted(p.stem for p in _definitions() if not _is_sweep(p))


def shipped_sweeps() -> list[str]:
    """Names of the shipped sweep files (``sweep_max_segment``): what ``rltops sweep`` runs."""
    return sorted(p.stem for p in _definitions() if _is_sweep(p))


def _definitions() -> list[Path]:
    return [p for p in (SHIPPED / "experiments").glob("*.toml") if p.is_file()]


def _is_sweep(path: Path) -> bool:
    """A sweep file has a ``[grid]`` of settings (docs/sweeps.md); an experiment has none."""
    try:
        return isinstance(tomllib.loads(path.read_text(encoding="utf-8")).get("grid"), dict)
    except (OSError, UnicodeDecodeError, tomllib.TOMLDecodeError):
        return False


def shipped_domain(name: str) -> Path:
    """The path of a shipped domain: ``shipped_domain("five_rooms")``."""
    return _find("domains", name, ".tops", shipped_domains())


def shipped_experiment(name: str) -> Path:
    """The path of a shipped experiment definition: ``shipped_experiment("paper")``."""
    stem = name.removesuffix(".toml")
    if stem in shipped_sweeps():
        raise UsageError(f"{stem} is a sweep, not an experiment: run it with `rltops sweep {stem}`")
    return _find("experiments", name, ".toml", shipped_experiments())


def shipped_sweep(name: str) -> Path:
    """The path of a shipped sweep file: ``shipped_sweep("sweep_max_segment")``."""
    return _find("experiments", name, ".toml", shipped_sweeps(), kind="sweep")


def _find(folder: str, name: str, suffix: str, known: list[str], kind: str = "") -> Path:
    stem = name[: -len(suffix)] if name.endswith(suffix) else name
    path = SHIPPED / folder / f"{stem}{suffix}"
    if stem in known and path.is_file():
        return path
    kind = kind or ("domain" if folder == "domains" else "experiment")
    raise UsageError(f"no shipped {kind} {name!r} (shipped: {', '.join(known) or 'none'})")
