"""Files shipped inside the package: the domains and experiment definitions of the repository.

In a source checkout ``rltops/shipped/domains`` and ``rltops/shipped/experiments``
are links to the top-level ``domains/`` and ``experiments/`` folders; a wheel
holds copies.  Either way the shipped definitions are found without a checkout,
and an experiment's ``domain = "../domains/…"`` resolves beside it.
"""

from __future__ import annotations

from pathlib import Path

from rltops.errors import UsageError

__all__ = [
    "SHIPPED",
    "shipped_domain",
    "shipped_domains",
    "shipped_experiment",
    "shipped_experiments",
]

SHIPPED = Path(__file__).parent / "shipped"
"""The folder holding ``domains/`` and ``experiments/``."""


def shipped_domains() -> list[str]:
    """Names of the shipped ``.tops`` domains (``five_rooms``, ``hexapod``, …)."""
    return sorted(p.stem for p in (SHIPPED / "domains").glob("*.tops"))


def shipped_experiments() -> list[str]:
    """Names of the shipped experiment definitions (``paper``, ``hexapod``, …)."""
    return sorted(p.stem for p in (SHIPPED / "experiments").glob("*.toml"))


def shipped_domain(name: str) -> Path:
    """The path of a shipped domain: ``shipped_domain("five_rooms")``."""
    return _find("domains", name, ".tops", shipped_domains())


def shipped_experiment(name: str) -> Path:
    """The path of a shipped experiment definition: ``shipped_experiment("paper")``."""
    return _find("experiments", name, ".toml", shipped_experiments())


def _find(folder: str, name: str, suffix: str, known: list[str]) -> Path:
    stem = name[: -len(suffix)] if name.endswith(suffix) else name
    path = SHIPPED / folder / f"{stem}{suffix}"
    if stem in known and path.is_file():
        return path
    kind = "domain" if folder == "domains" else "experiment"
    raise UsageError(f"no shipped {kind} {name!r} (shipped: {', '.join(known) or 'none'})")
