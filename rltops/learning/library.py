"""The RL-TOP library on disk: one ``.npz`` per Q-module (or ``.safetensors`` per network)
and a JSON manifest.

Layout of a library folder::

    manifest.json     format name and version, and per module: TOP name, pre-image,
                      post-condition, environment, state space, actions, learner,
                      file name and the file's SHA-256; then TRQ's goal-specific
                      values per goal (``goals``): the same per module, and the
                      plan values P(h, k) by high-level state (its atoms) and TOP
    go02.npz          array ``q``, float64, shape (n_states, n_actions)
    room4_go02.npz    a goal-specific module (TRQ) of TOP go02 for goal room4
    go24.safetensors  a neural module (docs/deep.md): its network's float32 parameters by
                      name, in safetensors' format; the manifest entry adds ``network`` (its
                      shape and observation encoder) and ``tensors`` (each name's shape)
    top_stats.json    what each TOP's executions did, counted (its own format and version,
                      :mod:`rltops.learning.top_stats`; docs/contradictions.md); the
                      manifest's ``statistics`` names it with its SHA-256; only when a
                      library has statistics, so one without is byte for byte as before

A library holding a network is written as format version 2 (tables alone stay version 1,
byte for byte), so an rltops that cannot read networks refuses it by its version.

Goal-specific values are kept apart from the re-usable Q-modules: they serve
one goal only, and a library re-used for another goal ignores them.

A save writes the whole library into a hidden sibling folder (every file
flushed to disk together, with one ``syncfs`` where Linux offers it), then
renames it into place — swapping it with an older library in one step where
Linux offers ``renameat2`` — so a library folder is always a complete older or
a complete newer library.  Loading never unpickles
(``allow_pickle=False``; a network file must parse as safetensors, so a pickle put in its
place is refused) and every damaged file is an error naming it: a
silently zeroed table would look like an unlearnt behaviour.
"""

from __future__ import annotations

import hashlib
import io
import json
import math
import re
from collections.abc import Iterable, Iterator
from pathlib import Path
from typing import Any

import numpy as np

from rltops.errors import RltopsError
from rltops.fileio import FileRefused, atomic_write_folder, read_regular
from rltops.learning.netmodule import NetModule
from rltops.learning.qmodule import DEFAULT_EPSILON, ModuleSignature, QModule
from rltops.learning.top_stats import FILE_NAME as STATS_FILE
from rltops.learning.top_stats import MAX_STATS_BYTES, StatisticsError, StatisticsTable

__all__ = [
    "FORMAT",
    "FORMAT_VERSION",
    "MANIFEST",
    "GoalValues",
    "ModuleMismatchError",
    "QLibrary",
    "QLibraryError",
]

FORMAT = "rltops-qlibrary"
FORMAT_VERSION = 2
"""The newest format this rltops reads and writes: 2 adds neural modules (a library of tables
alone is still written as version 1)."""
TABLES_VERSION = 1
"""The version a library of tables (and tile-coded weights) alone is written as."""
MANIFEST = "manifest.json"
NETWORK_SUFFIX = ".safetensors"
"""A neural module's file: safetensors' format, never a pickle."""

_SAFE = re.compile(r"[^A-Za-z0-9_.-]+")

MAX_MANIFEST_BYTES = 256 * 1024**2
"""A manifest larger than this is refused unread (one of 100,000 modules is about 50 MB)."""
_NPZ_OVERHEAD = 64 * 1024
"""Bytes an ``.npz`` holds beyond its table's (headers; the tables are stored uncompressed)."""


class QLibraryError(RltopsError):
    """A Q-library folder that cannot be read: missing, truncated, corrupt or too new."""


class ModuleMismatchError(QLibraryError):
    """A saved Q-module learnt for another behaviour or another state space than asked for."""


MAX_FILE_STEM = 120
"""The longest stem of a module's file name: a longer one (a ground TOP of long constants, its
goal before it) is cut and ends in a digest of the whole name, so every file name fits the
255 bytes a file system allows and stays distinct."""


def _file_name(top: str, taken: set[str], suffix: str = ".npz") -> str:
    base = _SAFE.sub("_", top).strip("._") or "module"
    if len(base) > MAX_FILE_STEM:  # short names keep their file names: old libraries unchanged
        digest = hashlib.sha256(top.encode("utf-8")).hexdigest()[:16]
        base = f"{base[: MAX_FILE_STEM - 17]}-{digest}"
    name, i = f"{base}{suffix}", 1
    while name.lower() in taken:
        i += 1
        name = f"{base}-{i}{suffix}"
    taken.add(name.lower())
    return name


def _npz_bytes(array: np.ndarray) -> bytes:
    buffer = io.BytesIO()
    np.savez(buffer, q=array)
    return buffer.getvalue()


def mismatch(saved: ModuleSignature, wanted: ModuleSignature, where: str) -> str | None:
    """Why a saved module cannot serve ``wanted``, naming both sides; None if it can."""
    if (saved.top, saved.pre, saved.post) != (wanted.top, wanted.pre, wanted.post):
        return (
            f"Q-module {saved.top!r} in {where} was learnt for another behaviour:\n"
            f"  saved:  {saved.top}: {saved.behaviour()}\n"
            f"  domain: {wanted.top}: {wanted.behaviour()}"
        )
    if saved.features != wanted.features:
        return (
            f"Q-module {saved.top!r} in {where} sees other features than the TOP:\n"
            f"  saved:  {saved.top} sees {saved.sees()}\n"
            f"  domain: {wanted.top} sees {wanted.sees()}"
        )
    if saved.network != wanted.network:
        return (
            f"Q-module {saved.top!r} in {where} was learnt by another network:\n"
            f"  saved:       {saved.network or 'a table'}\n"
            f"  environment: {wanted.network or 'a table'}"
        )
    if (saved.state_space, saved.n_states, saved.actions, saved.tiling) != (
        wanted.state_space,
        wanted.n_states,
        wanted.actions,
        wanted.tiling,
    ):
        return (
            f"Q-module {saved.top!r} in {where} was learnt in another state space:\n"
            f"  saved:       {saved.space()}\n"
            f"  environment: {wanted.space()}"
        )
    return None


PlanKey = tuple[frozenset[str], str]
"""A plan value's key: the high-level state (its atoms as text) and the TOP's name."""


class GoalValues:
    """TRQ's values for one goal: a goal-specific module per TOP and the plan values."""

    def __init__(self) -> None:
        self.modules: dict[str, QModule] = {}
        self.plan: dict[PlanKey, float] = {}


class QLibrary:
    """Q-modules by TOP name: what a run learnt, and what the next one re-uses.

    One module per TOP: a table (:class:`~rltops.learning.QModule`, also a tile coding's
    weights) or a network (:class:`~rltops.learning.netmodule.NetModule`); adding one
    replaces the other.  ``get``/``[]``/iteration give tables, :meth:`network` networks and
    :meth:`module` either.
    """

    def __init__(self, modules: Iterable[QModule | NetModule] = ()) -> None:
        self._modules: dict[str, QModule] = {}
        self._networks: dict[str, NetModule] = {}
        self.goals: dict[str, GoalValues] = {}
        """TRQ's goal-specific values by goal name (saved apart from the modules)."""
        self.source: Path | None = None
        self.statistics = StatisticsTable()
        """Each TOP's executions counted while these modules learnt (every run that re-used
        the library adds its own: :func:`rltops.studies.job.run_job`)."""
        for module in modules:
            self.add(module)

    @property
    def where(self) -> str:
        """Where the library came from, for messages: its folder, else "the library"."""
        return str(self.source) if self.source is not None else "the library"

    def goal_values(self, goal: str) -> GoalValues:
        """The goal-specific values kept for ``goal`` (a new, empty set if there are none)."""
        return self.goals.setdefault(goal, GoalValues())

    def add(self, module: QModule | NetModule) -> None:
        """Add or replace the module of ``module.signature.top`` (a table or a network)."""
        if isinstance(module, NetModule):
            self._modules.pop(module.signature.top, None)
            self._networks[module.signature.top] = module
            return
        if module.signature is None:
            raise QLibraryError(
                f"Q-module {module.name or '(unnamed)'} has no signature; "
                "only modules of a TOP in an environment can be kept in a library"
            )
        self._networks.pop(module.signature.top, None)
        self._modules[module.signature.top] = module

    def __contains__(self, name: object) -> bool:
        return name in self._modules or name in self._networks

    def __getitem__(self, name: str) -> QModule:
        try:
            return self._modules[name]
        except KeyError:
            known = ", ".join(self._modules) or "none"
            raise QLibraryError(f"no Q-module {name!r} in the library (modules: {known})") from None

    def __iter__(self) -> Iterator[QModule]:
        return iter(self._modules.values())

    def __len__(self) -> int:
        return len(self._modules) + len(self._networks)

    def names(self) -> tuple[str, ...]:
        """The TOP names that have a module (tables first, then networks)."""
        return tuple(self._modules) + tuple(self._networks)

    def get(self, name: str) -> QModule | None:
        """The table learnt for TOP ``name``, or None."""
        return self._modules.get(name)

    def network(self, name: str) -> NetModule | None:
        """The network learnt for TOP ``name``, or None."""
        return self._networks.get(name)

    def networks(self) -> tuple[NetModule, ...]:
        """Every network module, in the order they were added."""
        return tuple(self._networks.values())

    def module(self, name: str) -> QModule | NetModule | None:
        """The module of TOP ``name``, whichever kind, or None: what adoption checks."""
        found = self._modules.get(name)
        return found if found is not None else self._networks.get(name)

    def matching(self, tops: Iterable[str], environment: str) -> tuple[str, ...]:
        """The modules (by TOP name) learnt for one of ``tops`` in ``environment`` (its text,
        :func:`~rltops.learning.qmodule.environment_text`): those another domain could re-use."""
        wanted = set(tops)
        every: dict[str, QModule | NetModule] = {**self._modules, **self._networks}
        return tuple(
            name
            for name, module in sorted(every.items())
            if name in wanted
            and module.signature is not None
            and module.signature.environment == environment
        )

    def check(self, signature: ModuleSignature) -> None:
        """Raise :class:`ModuleMismatchError` if the module of that TOP does not match."""
        module = self.module(signature.top)
        if module is None or module.signature is None:
            return
        problem = mismatch(module.signature, signature, self.where)
        if problem is not None:
            raise ModuleMismatchError(problem)

    def module_for(
        self,
        signature: ModuleSignature,
        *,
        epsilon: float = DEFAULT_EPSILON,
        rng: np.random.Generator | int | None = None,
    ) -> QModule:
        """The re-usable module for a TOP, checked; a new zero one (added) if there is none.

        A re-used module gets ``epsilon``, and ``rng`` if one is given: randomness
        is never saved, so a run passes its own generator to make a loaded module
        draw from it.
        """
        self.check(signature)
        module = self._modules.get(signature.top)
        if module is None:
            module = QModule.for_signature(signature, epsilon=epsilon, rng=rng)
            self._modules[signature.top] = module
        else:
            module.epsilon = epsilon
            if rng is not None:
                module.reseed(rng)
        return module

    # -- disk ---------------------------------------------------------------------

    def save(self, directory: str | Path) -> Path:
        """Write the whole library into a sibling folder, then rename it to ``directory``.

        An existing library there is swapped out in one step (where Linux offers
        ``renameat2``; elsewhere two renames), so ``directory`` always holds a
        complete old or a complete new library; returns the manifest path.
        A folder holding anything but a Q-library is refused, never replaced.
        """
        folder = Path(directory)
        _check_replaceable(folder)
        taken: set[str] = {MANIFEST}
        files: dict[str, bytes] = {}
        entries = _entries(self._modules, "", taken, files)
        entries += _network_entries(self._networks, taken, files)
        goals = []
        for goal in sorted(self.goals):
            values = self.goals[goal]
            if not values.modules and not values.plan:
                continue
            plan = [
                {"state": sorted(state), "top": top, "value": value}
                for (state, top), value in sorted(
                    values.plan.items(), key=lambda kv: (sorted(kv[0][0]), kv[0][1])
                )
            ]
            modules = _entries(values.modules, f"{goal}@", taken, files)
            goals.append({"goal": goal, "modules": modules, "plan": plan})
        manifest: dict[str, Any] = {
            "format": FORMAT,
            "version": FORMAT_VERSION if self._networks else TABLES_VERSION,
            "modules": entries,
        }
        if goals:
            manifest["goals"] = goals
        if len(self.statistics):
            data = self.statistics.dumps().encode("utf-8")
            files[STATS_FILE] = data
            manifest["statistics"] = {
                "file": STATS_FILE,
                "sha256": hashlib.sha256(data).hexdigest(),
            }
        files[MANIFEST] = (json.dumps(manifest, indent=2) + "\n").encode("utf-8")
        try:
            atomic_write_folder(folder, files)  # every file on disk before the folder appears
        except OSError as exc:
            raise QLibraryError(f"cannot save the Q-library to {folder}: {exc}") from None
        return folder / MANIFEST

    @classmethod
    def load(
        cls,
        directory: str | Path,
        *,
        epsilon: float = DEFAULT_EPSILON,
        rng: np.random.Generator | int | None = None,
    ) -> QLibrary:
        """Read a library folder written by :meth:`save`; every defect is a QLibraryError."""
        folder = Path(directory)
        path = folder / MANIFEST
        if not path.exists():
            what = "no such folder" if not folder.exists() else f"no {MANIFEST} in it"
            raise QLibraryError(f"{folder} is not a saved Q-library ({what})")
        try:
            if path.stat().st_size > MAX_MANIFEST_BYTES:
                raise QLibraryError(f"{path} is corrupt: larger than {MAX_MANIFEST_BYTES:,} bytes")
            manifest = json.loads(read_regular(path, MAX_MANIFEST_BYTES).decode("utf-8"))
        except FileRefused as exc:  # a FIFO, a device: refused unread
            raise QLibraryError(str(exc)) from None
        except (OSError, UnicodeDecodeError) as exc:
            raise QLibraryError(f"cannot read {path}: {exc}") from None
        except json.JSONDecodeError as exc:
            raise QLibraryError(f"{path} is truncated or corrupt: not valid JSON ({exc})") from None
        except RecursionError:
            raise QLibraryError(f"{path} is corrupt: nested too deeply") from None
        entries = _check_manifest(manifest, path)
        library = cls()
        library.source = folder
        for module in _read_modules(entries, folder, path, epsilon, rng, ""):
            library.add(module)
        for goal in _check_goals(manifest, path):
            name = goal["goal"]
            values = library.goal_values(name)
            where = f"goal {name!r}: "
            for module in _read_modules(goal["modules"], folder, path, epsilon, rng, where):
                if not isinstance(module, QModule) or module.signature is None:
                    raise QLibraryError(f"{path} is corrupt: goal {name!r} lists a network")
                values.modules[module.signature.top] = module
            for item in goal["plan"]:
                values.plan[(frozenset(item["state"]), item["top"])] = float(item["value"])
        library.statistics = _read_statistics(manifest, folder, path)
        return library


def _read_statistics(manifest: dict[str, Any], folder: Path, path: Path) -> StatisticsTable:
    """The statistics the manifest names (checked by their checksum); none when it names none."""
    entry = manifest.get("statistics")
    if entry is None:
        return StatisticsTable()
    if (
        not isinstance(entry, dict)
        or entry.get("file") != STATS_FILE
        or not isinstance(entry.get("sha256"), str)
    ):
        raise QLibraryError(f"{path} is corrupt: 'statistics' is not {{file, sha256}}")
    file = folder / STATS_FILE
    try:
        data = read_regular(file, MAX_STATS_BYTES)
    except FileNotFoundError:
        raise QLibraryError(f"{file} is missing (listed in the manifest)") from None
    except FileRefused as exc:
        raise QLibraryError(str(exc)) from None
    except OSError as exc:
        raise QLibraryError(f"cannot read {file}: {exc}") from None
    if hashlib.sha256(data).hexdigest() != entry["sha256"]:
        raise QLibraryError(
            f"{file} is truncated or corrupt: its checksum does not match the manifest"
        )
    try:
        return StatisticsTable.from_json(json.loads(data.decode("utf-8")), str(file))
    except (UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise QLibraryError(f"{file} is corrupt: {exc}") from None
    except StatisticsError as exc:
        raise QLibraryError(str(exc)) from None


def _check_replaceable(folder: Path) -> None:
    """Refuse to replace a folder that holds anything but a saved Q-library (or nothing)."""
    if folder.is_symlink() or (folder.exists() and not folder.is_dir()):
        raise QLibraryError(f"cannot save a Q-library to {folder}: it is not a folder")
    if not folder.is_dir():
        return
    try:
        names = [p.name for p in folder.iterdir()]
    except OSError as exc:
        raise QLibraryError(f"cannot save a Q-library to {folder}: {exc}") from None
    foreign = [
        n
        for n in names
        if n not in (MANIFEST, STATS_FILE) and not n.endswith((".npz", NETWORK_SUFFIX))
    ]
    if foreign or (names and MANIFEST not in names):
        raise QLibraryError(
            f"cannot save a Q-library to {folder}: it holds other files "
            f"({', '.join(sorted(foreign or names)[:3])}), which a save would replace"
        )


def _entries(
    modules: dict[str, QModule],
    prefix: str,
    taken: set[str],
    files: dict[str, bytes],
) -> list[dict[str, Any]]:
    """Manifest entries of ``modules`` (sorted by TOP), their files put in ``files``."""
    entries = []
    for name in sorted(modules):
        module = modules[name]
        sig = module.signature
        assert sig is not None
        data = _npz_bytes(module.to_array())
        file = _file_name(prefix + sig.top, taken)
        files[file] = data
        entries.append(
            {
                **_signature_fields(sig),
                **({"features": list(sig.features)} if sig.features else {}),
                **({"tiling": sig.tiling} if sig.tiling else {}),
                **_saved_fields(module.learner, file, data),
            }
        )
    return entries


def _read_modules(
    entries: list[dict[str, Any]],
    folder: Path,
    path: Path,
    epsilon: float,
    rng: np.random.Generator | int | None,
    where: str,
) -> list[QModule | NetModule]:
    """The modules the manifest entries name, every file checked."""
    out: list[QModule | NetModule] = []
    seen: set[str] = set()
    for entry in entries:
        sig, file, digest = _entry(entry, path)
        module: QModule | NetModule
        if sig.network:
            shapes = _tensor_shapes(entry, path)
            params = _read_network(folder / file, digest, sig, shapes)
            module = NetModule(sig, params, epsilon=epsilon)
        else:
            array = _read_table(folder / file, digest, sig)
            module = QModule.for_signature(sig, q=array, epsilon=epsilon, rng=rng)
        learner = entry.get("learner", {})
        if isinstance(learner, dict):
            module.learner = {
                str(k): v for k, v in learner.items() if isinstance(v, str | float | int | bool)
            }
        if sig.top in seen:
            raise QLibraryError(f"{path} lists {where}Q-module {sig.top!r} twice")
        seen.add(sig.top)
        out.append(module)
    return out


def _check_goals(manifest: dict[str, Any], path: Path) -> list[dict[str, Any]]:
    """The manifest's goal-specific sections, their shape checked."""
    goals = manifest.get("goals", [])
    bad = QLibraryError(f"{path} is corrupt: 'goals' is not a list of goal sections")
    if not isinstance(goals, list):
        raise bad
    names: set[str] = set()
    for goal in goals:
        if not (
            isinstance(goal, dict)
            and isinstance(goal.get("goal"), str)
            and isinstance(goal.get("modules"), list)
            and all(isinstance(m, dict) for m in goal["modules"])
            and isinstance(goal.get("plan"), list)
        ):
            raise bad
        if goal["goal"] in names:
            raise QLibraryError(f"{path} lists goal {goal['goal']!r} twice")
        names.add(goal["goal"])
        for item in goal["plan"]:
            ok = (
                isinstance(item, dict)
                and isinstance(item.get("state"), list)
                and all(isinstance(a, str) for a in item["state"])
                and isinstance(item.get("top"), str)
                and isinstance(item.get("value"), float | int)
                and not isinstance(item.get("value"), bool)
                and math.isfinite(item["value"])
            )
            if not ok:
                raise QLibraryError(
                    f"{path} is corrupt: a plan value of goal {goal['goal']!r} is {item!r}"
                )
    return goals


def _check_manifest(manifest: object, path: Path) -> list[dict[str, Any]]:
    if not isinstance(manifest, dict) or manifest.get("format") != FORMAT:
        raise QLibraryError(f"{path} is not an rltops Q-library manifest")
    version = manifest.get("version")
    if not isinstance(version, int) or isinstance(version, bool):
        raise QLibraryError(f"{path} is corrupt: 'version' is {version!r}, not an integer")
    if version > FORMAT_VERSION:
        raise QLibraryError(
            f"{path} is format version {version}; this rltops reads up to {FORMAT_VERSION}"
        )
    modules = manifest.get("modules")
    if not isinstance(modules, list) or not all(isinstance(m, dict) for m in modules):
        raise QLibraryError(f"{path} is corrupt: 'modules' is not a list of objects")
    return modules


def _entry(entry: dict[str, Any], path: Path) -> tuple[ModuleSignature, str, str]:
    label = entry.get("top", "?")
    text_keys = ("top", "pre", "post", "environment", "state_space", "file", "sha256")
    for key in text_keys:
        if not isinstance(entry.get(key), str):
            raise QLibraryError(f"{path} is corrupt: module {label!r} has no text field {key!r}")
    n_states = entry.get("n_states")
    if not isinstance(n_states, int) or isinstance(n_states, bool) or n_states < 1:
        raise QLibraryError(f"{path} is corrupt: module {label!r} has n_states {n_states!r}")
    actions = entry.get("actions")
    if not (isinstance(actions, list) and actions and all(isinstance(a, str) for a in actions)):
        raise QLibraryError(f"{path} is corrupt: module {label!r} has actions {actions!r}")
    features = entry.get("features", [])
    if not (isinstance(features, list) and all(isinstance(f, str) for f in features)):
        raise QLibraryError(f"{path} is corrupt: module {label!r} has features {features!r}")
    tiling = entry.get("tiling", "")
    if not isinstance(tiling, str):
        raise QLibraryError(f"{path} is corrupt: module {label!r} has tiling {tiling!r}")
    network = entry.get("network", "")
    if not isinstance(network, str):
        raise QLibraryError(f"{path} is corrupt: module {label!r} has network {network!r}")
    file = entry["file"]
    if Path(file).name != file or file in ("", ".", ".."):
        raise QLibraryError(f"{path} is corrupt: module {label!r} has file {file!r}")
    sig = ModuleSignature(
        top=entry["top"],
        pre=entry["pre"],
        post=entry["post"],
        environment=entry["environment"],
        state_space=entry["state_space"],
        n_states=n_states,
        actions=tuple(actions),
        features=tuple(features),
        tiling=tiling,
        network=network,
    )
    return sig, file, entry["sha256"]


def _read_module_file(
    file: Path, digest: str, sig: ModuleSignature, limit: int, what: str
) -> bytes:
    """A module file's bytes: a regular file of at most ``limit`` bytes (``what`` it should
    hold says why not) whose checksum is the manifest's; a FIFO or a device is refused unread."""
    try:
        size = file.stat().st_size
        if size > limit:  # never read a huge file into memory to find out
            raise QLibraryError(
                f"{file} is corrupt: {size:,} bytes for {what} (Q-module {sig.top!r})"
            )
        data = read_regular(file, limit)
    except FileNotFoundError:
        raise QLibraryError(f"{file} is missing (listed in the manifest for {sig.top!r})") from None
    except FileRefused as exc:
        raise QLibraryError(f"{exc} (Q-module {sig.top!r})") from None
    except OSError as exc:
        raise QLibraryError(f"cannot read {file}: {exc}") from None
    if hashlib.sha256(data).hexdigest() != digest:
        raise QLibraryError(
            f"{file} is truncated or corrupt: its checksum does not match the manifest "
            f"(Q-module {sig.top!r}, {len(data)} bytes)"
        )
    return data


def _read_table(file: Path, digest: str, sig: ModuleSignature) -> np.ndarray:
    want_bytes = 8 * sig.n_states * sig.n_actions
    data = _read_module_file(
        file,
        digest,
        sig,
        want_bytes + _NPZ_OVERHEAD,
        f"a {sig.n_states} × {sig.n_actions} table",
    )
    try:
        with np.load(io.BytesIO(data), allow_pickle=False) as npz:
            if "q" not in npz.files:
                raise QLibraryError(f"{file} is corrupt: no array 'q' in it")
            array = np.asarray(npz["q"])
    except QLibraryError:
        raise
    except Exception as exc:
        raise QLibraryError(
            f"{file} is truncated or corrupt: {type(exc).__name__}: {exc}"
        ) from None
    want = (sig.n_states, sig.n_actions)
    if array.dtype != np.float64 or array.shape != want:
        raise QLibraryError(
            f"{file} is corrupt: table is {array.dtype} {array.shape}, "
            f"the manifest says float64 {want}"
        )
    if not np.all(np.isfinite(array)):
        raise QLibraryError(f"{file} is corrupt: table holds NaN or infinity")
    return array


def _signature_fields(sig: ModuleSignature) -> dict[str, Any]:
    """A manifest entry's first fields, what a module of either kind was learnt for."""
    return {
        "top": sig.top,
        "pre": sig.pre,
        "post": sig.post,
        "environment": sig.environment,
        "state_space": sig.state_space,
        "n_states": sig.n_states,
        "actions": list(sig.actions),
    }


def _saved_fields(learner: dict[str, Any], file: str, data: bytes) -> dict[str, Any]:
    """A manifest entry's last fields: the learner's record, the file and its checksum."""
    return {"learner": dict(learner), "file": file, "sha256": hashlib.sha256(data).hexdigest()}


def _network_entries(
    networks: dict[str, NetModule], taken: set[str], files: dict[str, bytes]
) -> list[dict[str, Any]]:
    """Manifest entries of neural modules (sorted by TOP), their safetensors files in ``files``."""
    if not networks:  # a library of tables only needs no safetensors (a core install lacks it)
        return []
    from safetensors.numpy import save

    entries = []
    for name in sorted(networks):
        module = networks[name]
        sig = module.signature
        data = save(module.to_arrays(), metadata={"network": sig.network})
        file = _file_name(sig.top, taken, NETWORK_SUFFIX)
        files[file] = data
        entries.append(
            {
                **_signature_fields(sig),
                "network": sig.network,
                "tensors": {k: list(v) for k, v in module.shapes().items()},
                **_saved_fields(module.learner, file, data),
            }
        )
    return entries


def _tensor_shapes(entry: dict[str, Any], path: Path) -> dict[str, tuple[int, ...]]:
    """A network entry's ``tensors``: each parameter's name and shape, checked."""
    label = entry.get("top", "?")
    tensors = entry.get("tensors")
    ok = isinstance(tensors, dict) and all(
        isinstance(shape, list)
        and all(isinstance(d, int) and not isinstance(d, bool) and d >= 0 for d in shape)
        for shape in tensors.values()
    )
    if not ok or not isinstance(tensors, dict):
        raise QLibraryError(f"{path} is corrupt: module {label!r} has tensors {tensors!r}")
    return {str(k): tuple(v) for k, v in tensors.items()}


def _read_network(
    file: Path, digest: str, sig: ModuleSignature, shapes: dict[str, tuple[int, ...]]
) -> dict[str, np.ndarray]:
    """A network's parameters from its safetensors file, checked against the manifest; a file
    of another format (a pickle, ``torch.save``'s zip) is refused, never unpickled."""
    if not file.name.endswith(NETWORK_SUFFIX):
        raise QLibraryError(
            f"{file} is not a {NETWORK_SUFFIX} file (Q-module {sig.top!r}): a network is "
            "read only from safetensors, never from a pickle"
        )
    want_bytes = sum(4 * math.prod(s) for s in shapes.values())
    data = _read_module_file(
        file, digest, sig, want_bytes + _NPZ_OVERHEAD, f"{want_bytes:,} bytes of parameters"
    )
    from safetensors.numpy import load

    try:
        params = load(data)
    except Exception as exc:
        raise QLibraryError(
            f"{file} is not a safetensors file ({type(exc).__name__}: {exc}); a network is "
            "never read from a pickle"
        ) from None
    got = {k: tuple(v.shape) for k, v in params.items()}
    if got != shapes or any(v.dtype != np.float32 for v in params.values()):
        raise QLibraryError(
            f"{file} is corrupt: its tensors {got} are not the manifest's float32 {shapes}"
        )
    if not all(np.all(np.isfinite(v)) for v in params.values()):
        raise QLibraryError(f"{file} is corrupt: a parameter holds NaN or infinity")
    return params
