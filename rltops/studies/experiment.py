"""Declarative experiments: configurations of goal sequences, run many times, in parallel.

An experiment file (TOML) names a domain, default learner, runs, trials and
seed, and a list of configurations.  A configuration is a sequence of phases
(goals) learnt one after the other with one Q-library, optionally starting from
the final Q-library of another configuration's run of the same index (the
paper's experiment 2 re-uses experiment 1b's behaviours run by run)::

    name = "paper"
    domain = "../domains/five_rooms.tops"      # relative to this file
    runs = 20
    trials = 400
    learner = "c-trace"

    [[configs]]
    name = "1a"
    label = "Monolithic"
    phases = [{ goal = "room4", monolithic = true }]

    [[configs]]
    name = "2"
    start_from = "1b"
    phases = [{ goal = "room3" }]

Every (configuration, run) is one job of :func:`rltops.studies.jobs.run_jobs`; its
randomness comes from ``SeedSequence(seed, spawn_key=(crc32(config name), run))``,
so results do not depend on ``jobs``, on the backend (local processes or Ray
tasks) or on which jobs ran before.  A job only computes: its record and
Q-library come back to this process, which writes the trials
(``runs/<config>/run-NNN.json``, a :class:`RunRecord`) and the Q-library
(``qlib/<config>/run-NNN``) atomically as each one returns (in a few threads,
so the disk's flushes overlap) — what makes Ctrl-C (or SIGTERM) safe, a
retried Ray task counted once, workers free of any shared disk, and
``--resume`` possible.
"""

from __future__ import annotations

import contextlib
import csv
import datetime as dt
import hashlib
import io
import itertools
import json
import math
import os
import re
import sys
import time
import tomllib
import weakref
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np

from rltops.errors import RltopsError, UsageError
from rltops.exec.continuous import GreedySuccess
from rltops.exec.core import DRAWS
from rltops.exec.executor import ExecutorConfig
from rltops.exec.settings import (
    LEARNING,
    MAX_STEP_CAP,
    STUDY,
    Fingerprint,
    Setting,
    SettingError,
    setting,
)
from rltops.fileio import (
    MAX_RECORD_BYTES,
    MAX_SMALL_RECORD_BYTES,
    FileRefused,
    atomic_write_text,
    folder_lock,
    is_regular,
    read_regular,
    read_regular_text,
    remove_leftovers,
    writable_folder,
)
from rltops.learning import QLibrary
from rltops.learning.learners import ParamValue, learner_settings
from rltops.model import Domain
from rltops.render.plots import Painter, plot_graph, plot_steps
from rltops.resources import shipped_experiment, shipped_experiments, shipped_sweeps
from rltops.studies import job as job_body
from rltops.studies.cells import csv_text, markdown_cell
from rltops.studies.job import Job, JobResult, PhaseSpec
from rltops.studies.jobs import (
    DEFAULT_BACKEND,
    Backend,
    Dispatch,
    DomainText,
    compile_ahead,
    interrupts_deferred,
    progress_bar,
    run_jobs,
)
from rltops.studies.metrics import FIRST as FIRST_TRIALS
from rltops.studies.metrics import (
    GreedySummary,
    curve_figures,
    greedy_figures,
    held_out_figures,
    standard_error,
)
from rltops.studies.records import PhaseRecord, PhaseShape, RecordError, RunRecord, checked_run
from rltops.studies.tracking import Evaluation, Tracker

__all__ = [
    "MAX_DEFINITION_BYTES",
    "MAX_STEP_CAP",
    "NAME_PATTERN",
    "ConfigSpec",
    "ExperimentFolder",
    "ExperimentResult",
    "ExperimentSpec",
    "PhaseRecord",
    "PhaseSpec",
    "RunRecord",
    "check_name",
    "compile_folders",
    "find_definition",
    "inside",
    "key_line",
    "label_text",
    "load_experiment",
    "ordering_check",
    "parse_experiment",
    "read_definition",
    "run_experiment",
    "run_folders",
    "track_folders",
]

_LEARNING_KEYS = {x.key for x in LEARNING if x.name != "engine"}
"""Every learning setting of the table, by its file name: at the top (for every phase), in a
configuration (for its phases) or in a phase; the nearest wins.  The engine is not part of a
definition (results do not depend on it): ``--engine`` chooses it."""
_PHASE_KEYS = {"goal", "trials", "record"} | _LEARNING_KEYS
_CONFIG_KEYS = {"name", "label", "phases", "start_from"} | _LEARNING_KEYS
_TOP_KEYS = {"name", "title", "domain", "configs", "paper", "curve"}
_TOP_KEYS |= {x.name for x in STUDY} | _LEARNING_KEYS


@dataclass(frozen=True)
class ConfigSpec:
    """A named sequence of phases sharing one Q-library per run."""

    name: str
    label: str
    phases: tuple[PhaseSpec, ...]
    start_from: str | None = None


@dataclass(frozen=True)
class ExperimentSpec:
    """A whole experiment; ``paper`` holds the published figures to print beside ours."""

    name: str
    title: str
    domain_path: str
    runs: int
    trials: int
    seed: int
    configs: tuple[ConfigSpec, ...]
    paper: Mapping[str, Any] = field(default_factory=dict)
    source: str = ""
    curve: str = "cumulative"
    """``"steps"`` also draws steps per trial on a log scale (``steps.png``), the form of
    Sutton & Barto's Mountain Car curves; ``"cumulative"`` only Graph 1's form."""

    def config(self, name: str) -> ConfigSpec:
        """The configuration called ``name``; a usage error names the experiment."""
        for c in self.configs:
            if c.name == name:
                return c
        raise UsageError(f"experiment {self.name} has no configuration {name!r}")


def file_error(path: str, message: str) -> UsageError:
    """A mistake in a study file (an experiment's or a sweep's): ``path: message``."""
    return UsageError(f"{path}: {message}")


def check_keys(path: str, where: str, table: Mapping[str, Any], allowed: set[str]) -> None:
    """Refuse a key the table does not take, naming it and the ones it does."""
    unknown = sorted(set(table) - allowed)
    if unknown:
        raise file_error(
            path,
            f"unknown key(s) in {where}: {', '.join(unknown)} (allowed: {', '.join(sorted(allowed))})",
        )


NAME_PATTERN = re.compile(r"[A-Za-z0-9_][A-Za-z0-9_-]{0,63}")
"""An experiment's or a configuration's name: it names folders, so letters, digits, ``_``, ``-``."""

_PAPER_KEYS = {"ordering", "ratio_configs", "first_20", "first_20_ratio", "notes"}


def check_name(path: str, where: str, value: Any, text: str = "") -> str:
    """``value`` if it is a name (:data:`NAME_PATTERN`), else a one-line error naming ``where``
    (and, found in the file's ``text``, its line: ``file.toml:7: configs[1].name …``)."""
    if not isinstance(value, str) or not NAME_PATTERN.fullmatch(value):
        line = key_line(text, where)
        raise file_error(
            path if line is None else f"{path}:{line}",
            f"{where} must be a name of letters, digits, _ and - (at most 64, not starting "
            f"with -; it names folders), not {value!r}",
        )
    return value


_HEADER = re.compile(r"\s*\[")
_WHERE = re.compile(r"(?:(\w+)\[(\d+)\]\.)?(\w+)")


def key_line(text: str, where: str) -> int | None:
    """The line of ``where`` (``name``, or ``configs[3].name`` under the fourth
    ``[[configs]]``) in a TOML ``text``; None when it is not written so (an inline table)."""
    found = _WHERE.fullmatch(where)
    if found is None or not text:
        return None
    table, index, key = found.groups()
    lines = text.splitlines()
    start = 0
    if table is not None:
        header = re.compile(rf"\s*\[\[\s*{re.escape(table)}\s*\]\]")
        starts = [i + 1 for i, line in enumerate(lines) if header.match(line)]
        if int(index) >= len(starts):
            return None
        start = starts[int(index)]
    assign = re.compile(rf"\s*{re.escape(key)}\s*=")
    for i in range(start, len(lines)):
        if _HEADER.match(lines[i]):
            return None
        if assign.match(lines[i]):
            return i + 1
    return None


def _str(path: str, where: str, value: Any) -> str:
    if not isinstance(value, str):
        raise file_error(path, f"{where} must be a string, not {value!r}")
    return value


MAX_LABEL = 200
"""The longest label or title of a definition (they head tables and plots)."""

_CONTROL = re.compile(r"[\x00-\x1f\x7f-\x9f\u2028\u2029]")


def label_text(path: str, where: str, value: Any) -> str:
    """A label or title: a string of at most :data:`MAX_LABEL` characters on one line (no
    newline or other control character, which would break the reports' rows)."""
    text = _str(path, where, value)
    if _CONTROL.search(text):
        raise file_error(
            path,
            f"{where} must be one line of text (no newline or control character), "
            f"not {text[:60]!r}",
        )
    if len(text) > MAX_LABEL:
        raise file_error(path, f"{where} has {len(text):,} characters, more than {MAX_LABEL}")
    return text


def _bool(path: str, where: str, value: Any) -> bool:
    if not isinstance(value, bool):
        raise file_error(path, f"{where} must be true or false (no quotes), not {value!r}")
    return value


def _float(path: str, where: str, value: Any) -> float:
    if isinstance(value, bool) or not isinstance(value, int | float):
        raise file_error(path, f"{where} must be a number, not {value!r}")
    if not math.isfinite(value):
        raise file_error(path, f"{where} must be a finite number, not {value!r}")
    return float(value)


def _no_dates(path: str, where: str, value: Any) -> None:
    """Refuse TOML dates and times anywhere: no setting of an experiment is one."""
    if isinstance(value, dt.date | dt.time):
        raise file_error(path, f"{where} must not be a date or time, not {value!r}")
    if isinstance(value, dict):
        for k, v in value.items():
            _no_dates(path, f"{where}.{k}" if where else str(k), v)
    elif isinstance(value, list):
        for i, v in enumerate(value):
            _no_dates(path, f"{where}[{i}]", v)


def _paper(path: str, value: Any) -> dict[str, Any]:
    """The ``[paper]`` table, its keys and types checked."""
    if not isinstance(value, dict):
        raise file_error(path, "`paper` must be a table")
    check_keys(path, "paper", value, _PAPER_KEYS)
    for key in ("ordering", "ratio_configs", "notes"):
        items = value.get(key, [])
        if not isinstance(items, list) or not all(isinstance(x, str) for x in items):
            raise file_error(path, f"paper.{key} must be an array of strings, not {items!r}")
    if "first_20_ratio" in value:
        _float(path, "paper.first_20_ratio", value["first_20_ratio"])
    first = value.get("first_20", {})
    if not isinstance(first, dict):
        raise file_error(path, f"paper.first_20 must be a table of numbers, not {first!r}")
    for k, v in first.items():
        _float(path, f"paper.first_20.{k}", v)
    return value


def _checked(path: str, text: str, where: str, s: Setting, value: Any) -> Any:
    """``value`` through the table's one validator; a mistake is ``file:line: error: …``."""
    label = f"{where}.{s.key}" if where else s.key
    try:
        return s.check(value, label)
    except SettingError as exc:
        line = key_line(text, label)
        at = path if line is None else f"{path}:{line}"
        raise UsageError(f"{at}: error: {exc}") from None


def _level(
    path: str, text: str, where: str, table: Mapping[str, Any], inherited: Mapping[str, Any]
) -> dict[str, Any]:
    """The learning settings at one level of a file (the top, a configuration, a phase): its
    own over those it inherits.  A level that changes the learner without giving ``params``
    starts from none (another learner's parameters need not apply)."""
    out = dict(inherited)
    for s in LEARNING:
        if s.key in table:
            out[s.name] = _checked(path, text, where, s, table[s.key])
    if "params" not in table and out["learner"] != inherited["learner"]:
        out["learner_params"] = ()
    return out


@dataclass(frozen=True)
class _Source:
    """Where an experiment file's values come from: its name for errors, its text for lines."""

    path: str
    lines: str
    """The file's text, for a mistake's line number ("" when there are no lines to point at)."""


def _toml(path: str, text: str) -> dict[str, Any]:
    """The file as TOML, or a one-line error."""
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise file_error(path, f"not valid TOML: {exc}") from None
    except RecursionError:
        raise file_error(path, "not valid TOML: nested too deeply") from None


def _phase(src: _Source, where: str, ph: Any, last: bool, inherited: Mapping[str, Any],
           trials: int) -> PhaseSpec:  # fmt: skip
    """One ``{ goal = … }`` table of a configuration's ``phases``."""
    path = src.path
    if not isinstance(ph, dict) or "goal" not in ph:
        raise file_error(path, f"{where} must be a table with a `goal`")
    check_keys(path, where, ph, _PHASE_KEYS)
    goal = _str(path, f"{where}.goal", ph["goal"])
    record = _bool(path, f"{where}.record", ph.get("record", last))
    settings = _level(path, src.lines, where, ph, inherited)
    try:
        cfg = ExecutorConfig(**settings)
    except RltopsError as exc:
        raise file_error(path, f"{where}: {exc}") from None
    n = _checked(path, src.lines, where, setting("trials"), ph.get("trials", trials))
    return PhaseSpec(goal, n, cfg, record)


def _config(src: _Source, i: int, raw: Any, top: Mapping[str, Any], trials: int) -> ConfigSpec:
    """The ``i``-th ``[[configs]]`` table: its name, label, phases and ``start_from``."""
    path, where = src.path, f"configs[{i}]"
    if not isinstance(raw, dict):
        raise file_error(path, f"{where} must be a table")
    check_keys(path, where, raw, _CONFIG_KEYS)
    if "name" not in raw:
        raise file_error(path, f"{where} needs a unique `name`")
    name = check_name(path, f"{where}.name", raw["name"], src.lines)
    inherited = _level(path, src.lines, where, raw, top)
    raw_phases = raw.get("phases")
    if not isinstance(raw_phases, list) or not raw_phases:
        raise file_error(path, f"{where} needs `phases`, an array of {{ goal = ... }} tables")
    last = len(raw_phases) - 1
    phases = tuple(
        _phase(src, f"{where}.phases[{j}]", ph, j == last, inherited, trials)
        for j, ph in enumerate(raw_phases)
    )
    if not any(p.record for p in phases):
        raise file_error(path, f"{where}: no phase has record = true, so it has no curve")
    start_from = raw.get("start_from")
    if start_from is not None:
        check_name(path, f"{where}.start_from", start_from, src.lines)
    label = label_text(path, f"{where}.label", raw.get("label", name))
    return ConfigSpec(name, label, phases, start_from)


def _configs(src: _Source, data: Mapping[str, Any], trials: int) -> tuple[ConfigSpec, ...]:
    """Every configuration, names unique, ``start_from`` naming another, no cycles."""
    path = src.path
    if not isinstance(data["configs"], list) or not data["configs"]:
        raise file_error(path, "`configs` must be a non-empty array of tables ([[configs]])")
    top = _level(path, src.lines, "", data, {x.name: x.default for x in LEARNING})
    configs: list[ConfigSpec] = []
    for i, raw in enumerate(data["configs"]):
        c = _config(src, i, raw, top, trials)
        if any(c.name == other.name for other in configs):
            raise file_error(path, f"configs[{i}] needs a unique `name` (got {c.name!r} twice)")
        configs.append(c)
    known = {c.name for c in configs}
    for c in configs:
        if c.start_from is not None and (c.start_from not in known or c.start_from == c.name):
            raise file_error(
                path,
                f"configuration {c.name}: start_from {c.start_from!r} is not another configuration",
            )
    _order(configs, path)  # rejects cycles
    return tuple(configs)


def _paper_of(path: str, data: Mapping[str, Any], known: set[str]) -> dict[str, Any]:
    """The ``[paper]`` table, its ordering naming configurations of this file."""
    paper = _paper(path, data.get("paper", {}))
    ordering = paper.get("ordering")
    if ordering is not None:
        if not isinstance(ordering, list) or len(ordering) < 2:
            raise file_error(
                path, "paper.ordering must list at least two configurations, highest first"
            )
        unknown = [str(n) for n in ordering if str(n) not in known]
        if unknown:
            raise file_error(path, f"paper.ordering names no configuration: {', '.join(unknown)}")
    return paper


def parse_experiment(
    text: str, path: str = "<experiment>", base_dir: str | None = None
) -> ExperimentSpec:
    """Read an experiment definition; every mistake is a one-line :class:`UsageError`."""
    data = _toml(path, text)
    if "grid" in data and "experiment" in data:  # a sweep file given where an experiment goes
        raise file_error(
            path, f"a sweep file, not an experiment: run it with `rltops sweep {path}`"
        )
    check_keys(path, "the experiment", data, _TOP_KEYS)
    for key in ("name", "domain", "configs"):
        if key not in data:
            raise file_error(path, f"missing `{key}`")
    _no_dates(path, "", data)
    # lines of the file itself (a sweep's inline [experiment] arrives re-written: no lines)
    src = _Source(path, "" if path.endswith("[experiment]") else text)
    check_name(path, "name", data["name"], src.lines)
    if "title" in data:
        label_text(path, "title", data["title"])
    base = Path(base_dir) if base_dir is not None else Path(path).parent
    domain_path = str((base / _str(path, "domain", data["domain"])).resolve())
    if not domain_path.endswith(".tops"):  # never read another file as a domain, nor quote it
        raise file_error(path, f"domain must be a .tops file, not {Path(domain_path).name!r}")
    study = {x.name: _checked(path, src.lines, "", x, data.get(x.name, x.default)) for x in STUDY}
    configs = _configs(src, data, study["trials"])
    paper = _paper_of(path, data, {c.name for c in configs})
    curve = _str(path, "curve", data.get("curve", "cumulative"))
    if curve not in ("cumulative", "steps"):
        raise file_error(path, f'curve must be "cumulative" or "steps", not {curve!r}')
    return ExperimentSpec(
        str(data["name"]),
        str(data.get("title", data["name"])),
        domain_path,
        study["runs"],
        study["trials"],
        study["seed"],
        configs,
        paper,
        text,
        curve,
    )


def _order(configs: Sequence[ConfigSpec], path: str = "") -> list[list[ConfigSpec]]:
    """Waves of configurations: each wave depends only on earlier ones."""
    done: set[str] = set()
    left = list(configs)
    waves: list[list[ConfigSpec]] = []
    while left:
        wave = [c for c in left if c.start_from is None or c.start_from in done]
        if not wave:
            raise file_error(path, "start_from forms a cycle: " + ", ".join(c.name for c in left))
        waves.append(wave)
        done.update(c.name for c in wave)
        left = [c for c in left if c not in wave]
    return waves


def find_definition(name: str) -> Path:
    """A path, or a name: ``experiments/NAME.toml`` here, else a shipped definition (``paper``)."""
    direct = Path(name)
    if direct.is_file():
        return direct
    if direct.suffix == ".toml" or len(direct.parts) > 1:
        raise UsageError(f"no experiment file {name}")
    local = Path.cwd() / "experiments" / f"{name}.toml"
    if local.is_file():
        return local
    if name in shipped_experiments() or name in shipped_sweeps():
        return shipped_experiment(name)  # a sweep's name: an error saying so
    raise UsageError(
        f"no experiment named {name!r}: no {local}, and the shipped ones are "
        f"{', '.join(shipped_experiments())}"
    )


def read_definition(path: Path) -> str:
    """A definition file's text; unreadable, too large or not UTF-8 is a one-line error."""
    try:
        if path.stat().st_size > MAX_DEFINITION_BYTES:
            raise UsageError(f"{path}: larger than {MAX_DEFINITION_BYTES:,} bytes")
        data = read_regular(path, MAX_DEFINITION_BYTES)  # a FIFO or a device: refused unread
    except FileRefused as exc:
        raise UsageError(str(exc)) from None
    except OSError as exc:
        raise UsageError(f"cannot read {path}: {exc.strerror or exc}") from None
    try:
        return data.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise UsageError(f"{path}: not UTF-8 text (byte {exc.start})") from None


MAX_DEFINITION_BYTES = 4_000_000
"""An experiment or sweep file larger than this is refused (they are a few kB)."""


def load_experiment(name_or_path: str) -> ExperimentSpec:
    """The experiment a shipped name or a file names, parsed and checked."""
    path = find_definition(name_or_path)
    return parse_experiment(read_definition(path), str(path))


def with_overrides(
    spec: ExperimentSpec, *, only: Sequence[str] | None = None, **settings: Any
) -> ExperimentSpec:
    """The same experiment with overrides: ``settings`` are settings of the table by name
    (``params`` for the learner's; ``None`` leaves one alone); a learning setting is set in
    every phase, ``trials`` sets every phase's, and a new ``learner`` without ``params`` drops
    the old learner's parameters.

    ``only`` keeps the named configurations (and, silently, none other: a kept
    configuration that starts from a dropped one is an error).
    """
    given = {setting(k).name: v for k, v in settings.items() if v is not None}
    for k, v in given.items():
        given[k] = setting(k).check(v)
    study = {k: given.pop(k) for k in [x.name for x in STUDY] if k in given}
    if "learner" in given:
        given.setdefault("learner_params", ())
    chosen = _kept(spec, only)
    configs = []
    for c in chosen:
        phases = []
        for p in c.phases:
            try:
                cfg = replace(p.config, **given)
            except RltopsError as exc:
                raise UsageError(
                    f"configuration {c.name} ({c.label}): {exc}; leave it out with --only"
                ) from None
            phases.append(replace(p, trials=study.get("trials", p.trials), config=cfg))
        configs.append(replace(c, phases=tuple(phases)))
    return replace(
        spec,
        runs=study.get("runs", spec.runs),
        trials=study.get("trials", spec.trials),
        seed=study.get("seed", spec.seed),
        configs=tuple(configs),
    )


def _kept(spec: ExperimentSpec, only: Sequence[str] | None) -> tuple[ConfigSpec, ...]:
    """The configurations ``only`` keeps (all without it), refusing unknown names and a kept
    configuration that starts from a dropped one."""
    if not only:
        return spec.configs
    names = {c.name for c in spec.configs}
    unknown = [n for n in only if n not in names]
    if unknown:
        raise UsageError(
            f"experiment {spec.name} has no configuration {', '.join(unknown)} "
            f"(configurations: {', '.join(sorted(names))})"
        )
    chosen = tuple(c for c in spec.configs if c.name in only)
    for c in chosen:
        if c.start_from is not None and c.start_from not in only:
            raise UsageError(f"configuration {c.name} starts from {c.start_from}: keep both")
    return chosen


# ---------------------------------------------------------------------------
# running


def _write_run(out: str | Path, record: RunRecord, library: QLibrary) -> None:
    """A finished run's Q-library, then its ``run-NNN.json``, each atomically."""
    library.save(inside(out, _lib_path(out, record.config, record.run)))
    text = json.dumps(record.to_json()) + "\n"
    atomic_write_text(inside(out, _run_path(out, record.config, record.run)), text)


def inside(out: str | os.PathLike[str], path: Path) -> Path:
    """``path``, checked to lie under the results folder ``out`` (names are checked when read;
    this is the last guard: nothing is ever written elsewhere)."""
    root = os.path.realpath(out)
    real = os.path.realpath(path)
    if os.path.commonpath([root, real]) != root or real == root:
        raise UsageError(f"refusing to write {path}: it is not inside the results folder {out}")
    return path


def _run_path(out: str | Path, config: str, run: int) -> Path:
    return Path(out) / "runs" / config / f"run-{run:03d}.json"


def _lib_path(out: str | Path, config: str, run: int) -> Path:
    return Path(out) / "qlib" / config / f"run-{run:03d}"


@dataclass
class ExperimentResult:
    """Finished runs by configuration (in run order); ``interrupted`` when Ctrl-C stopped it."""

    spec: ExperimentSpec
    out: Path
    runs: dict[str, list[RunRecord]]
    seconds: float
    interrupted: bool = False
    files: list[Path] = field(default_factory=list)
    earlier_seconds: float = 0.0
    """Wall seconds of the sessions before a resume (``timing.json`` counts them all)."""
    compile_seconds: float = 0.0
    """Of this session's ``seconds``, those spent compiling (or loading) the compiled code before
    the runs began (:func:`rltops.studies.jobs.compile_ahead`): in no progress estimate."""

    def __post_init__(self) -> None:
        """Runs given as dicts (the JSON form, as before :class:`RunRecord`) become records."""
        for name, runs in self.runs.items():
            self.runs[name] = [
                run if isinstance(run, RunRecord) else _record_from_mapping(name, run)
                for run in runs
            ]

    def recorded_steps(self, config: str) -> np.ndarray:
        """``runs × trials`` steps of the recorded phases of a configuration (run order)."""
        rows = [run.recorded_steps for run in sorted(self.runs.get(config, []), key=_run_no)]
        return np.array(rows, dtype=np.int64)

    def greedy(self, config: str) -> list[GreedySummary]:
        """The greedy summaries of a configuration's recorded phases, run by run."""
        return [
            ph.greedy
            for run in self.runs.get(config, [])
            for ph in run.phases
            if ph.record and ph.greedy is not None
        ]

    def held_out(self, config: str) -> list[GreedySuccess]:
        """Continuous worlds: the held-out greedy results of a configuration's recorded phases."""
        return [
            ph.held_out
            for run in self.runs.get(config, [])
            for ph in run.phases
            if ph.record and ph.held_out is not None
        ]

    def capped(self, config: str, *, recorded_only: bool = False) -> int:
        """Trials cut by the step cap, in every phase (or in the recorded ones only)."""
        return sum(
            sum(ph.capped)
            for run in self.runs.get(config, [])
            for ph in run.phases
            if ph.record or not recorded_only
        )


def _record_from_mapping(config: str, data: Mapping[str, Any]) -> RunRecord:
    """A record from a possibly partial dict: missing fields take neutral defaults."""
    phases = [
        {"goal": "", "record": True, "capped": [0] * len(ph["steps"]), "greedy": None, **ph}
        for ph in data["phases"]
    ]
    return RunRecord.from_json({"config": config, "seconds": 0.0, **data, "phases": phases})


def _run_no(run: RunRecord) -> int:
    return run.run


def _existing(
    out: Path, spec: ExperimentSpec, expected: Callable[[str, int], str] | None = None
) -> dict[tuple[str, int], RunRecord]:
    """The finished runs in ``out``: a damaged run file is redone (and said so on stderr); one
    whose fingerprint is not ``expected(config, run)`` is refused (results are never mixed)."""
    found: dict[tuple[str, int], RunRecord] = {}
    for c in spec.configs:
        for r in range(spec.runs):
            p = _run_path(out, c.name, r)
            if not os.path.lexists(p):
                continue
            shown = p.relative_to(out)
            if not (_lib_path(out, c.name, r) / "manifest.json").is_file():
                print(
                    f"{out}: {shown} has no Q-library beside it: redoing that run", file=sys.stderr
                )
                continue
            want = None if expected is None else expected(c.name, r)
            try:
                rec = _checked_record(p, c, r, want)
            except RecordError as exc:
                print(
                    f"{out}: {shown} is incomplete or damaged: redoing that run ({exc})",
                    file=sys.stderr,
                )
                if not is_regular(p):  # a FIFO, a link to a device: not left for the rewrite
                    p.unlink()
                continue
            except _ForeignRun:
                raise UsageError(
                    f"{out}: {shown} was not written by this experiment's configuration {c.name} "
                    f"run {r} (its fingerprint differs); remove it to redo that run"
                ) from None
            found[(c.name, r)] = rec
    return found


def _refuse_foreign(folder: Path) -> None:
    """Refuse a folder holding results that are not an experiment's (``learn --out``'s)."""
    if not (folder / "experiment.toml").is_file() and any((folder / n).exists() for n in _RESULTS):
        raise UsageError(
            f"{folder} holds results that are not an experiment's (e.g. `rltops learn --out`); "
            "use another --out"
        )


class _ForeignRun(Exception):
    """A run file with another slot's fingerprint (copied from another configuration or run)."""


def _checked_record(path: Path, c: ConfigSpec, run: int, fingerprint: str | None) -> RunRecord:
    """Run ``run`` of ``c`` from its file, every field checked (:func:`checked_run`) and its
    fingerprint compared (``None``: a folder from before fingerprints); a damaged file is a
    :class:`RecordError`, one written for another slot :class:`_ForeignRun`."""
    try:
        data = json.loads(read_regular_text(path, MAX_RECORD_BYTES))
    except OSError as exc:
        raise RecordError(str(exc) if isinstance(exc, FileRefused) else "unreadable") from None
    except (ValueError, RecursionError):
        raise RecordError("not valid JSON") from None
    written = data.get("fingerprint") if isinstance(data, dict) else None
    if fingerprint is not None and isinstance(written, str) and written != fingerprint:
        raise _ForeignRun
    shapes = [PhaseShape(p.goal, p.record, p.trials, p.config.step_cap) for p in c.phases]
    record = checked_run(data, c.name, run, shapes)
    if fingerprint is not None and record.fingerprint != fingerprint:
        raise RecordError("it has no fingerprint")
    return record


def _read_record(path: Path, limit: int = MAX_DEFINITION_BYTES) -> str:
    """A record of a results folder (its definition, its fingerprint) as text: a regular file
    within ``limit`` bytes; a FIFO, a device or a huge file is a one-line error naming it."""
    try:
        return read_regular_text(path, limit)
    except FileRefused as exc:
        raise UsageError(str(exc)) from None
    except UnicodeDecodeError:
        raise UsageError(f"{path}: not UTF-8 text") from None


class ExperimentFolder:
    """One experiment's results folder while its runs go: what is left, and where results go.

    Opening it checks the folder (another definition is refused, finished
    results need ``resume``), records the definition and reads the finished
    runs.  :meth:`todo` and :meth:`follow_up` name the jobs that can start;
    :meth:`write` writes a returned run — its Q-library, then its
    ``run-NNN.json``, each atomically — in this process, whichever backend
    ran it, and :meth:`finish` then counts it.
    """

    def __init__(
        self,
        spec: ExperimentSpec,
        out: str | os.PathLike[str],
        *,
        resume: bool,
        index: int = 0,
        lock: bool = True,
    ) -> None:
        """Check and prepare ``out`` for ``spec``; ``index`` tells this folder's jobs apart.
        ``lock``: hold ``out``'s folder lock (:func:`~rltops.fileio.folder_lock`) until
        :meth:`close`, a second writer refused (a sweep holds its own folder's instead)."""
        from rltops.lang import load

        folder = Path(out)
        writable_folder(folder)
        domain = load(spec.domain_path)  # every check before anything is written
        for c in spec.configs:
            for p in c.phases:
                domain.goal(p.goal)
        if domain.environment is None:
            raise UsageError(f"{spec.domain_path}: the domain has no `environment` line")
        self.spec = spec
        self.out = folder
        self.index = index
        self.domain = DomainText.of(domain)
        text = _definition_text(spec)
        self.fingerprint = _fingerprint(text, domain, self.domain.text)
        _refuse_foreign(folder)  # before the lock, so a refused folder is left as it was
        self._lock = contextlib.ExitStack()
        if lock:  # before the folder is looked at: a writer that began since is seen
            self._lock.enter_context(folder_lock(folder, "--out"))
        try:
            self._open(spec, folder, text, resume=resume, locked=lock)
        except BaseException:
            self.close()
            raise

    def _open(
        self, spec: ExperimentSpec, folder: Path, text: str, *, resume: bool, locked: bool
    ) -> None:
        """Check what ``folder`` holds (results of another definition are refused), write
        the definition and fingerprint, and read the finished runs back, each checked."""
        definition = folder / "experiment.toml"
        if locked:  # temporaries of a writer killed mid-write (none is alive: we hold the lock)
            remove_leftovers(folder)
        finished = any((folder / "runs").glob("*/run-*.json"))
        had_fingerprint = (folder / FINGERPRINT).is_file()
        if definition.is_file():
            if finished:  # with no finished run (a failed start) there is nothing to mix
                _check_same(folder, _read_record(definition), text, self.fingerprint)
            if not resume and finished:
                raise UsageError(
                    f"{folder} already holds results: pass --resume {folder} to finish them"
                )
        else:
            _refuse_foreign(folder)
        atomic_write_text(definition, text)
        legacy = finished and not had_fingerprint  # written by an rltops without fingerprints
        if not legacy:  # a legacy folder stays one: its runs have no fingerprints to compare
            atomic_write_text(folder / FINGERPRINT, json.dumps(self.fingerprint, indent=2) + "\n")
        expected = None if legacy else self.run_fingerprint
        self.done = _existing(folder, spec, expected) if resume else {}
        self.earlier_seconds = _earlier_seconds(folder) if resume and self.done else 0.0
        self.details = False
        """Jobs send every recorded trial's details back (``--tensorboard`` logs them)."""
        self.track_as = ""
        """Where this folder's runs are logged under ``--tensorboard``'s folder (a sweep's
        point: ``point-NNN``)."""
        self._dependants: dict[str, list[ConfigSpec]] = {}
        self._read_back: dict[tuple[str, int], QLibrary] = {}
        """Libraries written this session that other runs start from, read back by the writer."""
        for c in spec.configs:
            if c.start_from is not None:
                self._dependants.setdefault(c.start_from, []).append(c)

    def close(self) -> None:
        """Let go of the folder lock (the kernel does it too, however the process ends)."""
        self._lock.close()

    def run_fingerprint(self, config: str, run: int) -> str:
        """What run ``run`` of ``config`` depends on, hashed: the folder's fingerprint and the slot."""
        return _digest(json.dumps([self.fingerprint, config, run], sort_keys=True))

    def _ready(self, c: ConfigSpec, r: int) -> bool:
        return (c.name, r) not in self.done and (
            c.start_from is None or (c.start_from, r) in self.done
        )

    def _job(self, c: ConfigSpec, r: int) -> Job:
        start = None
        if c.start_from is not None:  # read here and sent: a worker needs no shared disk
            start = self._read_back.pop((c.start_from, r), None)
            if start is None:
                start = QLibrary.load(_lib_path(self.out, c.start_from, r))
        fingerprint = self.run_fingerprint(c.name, r)
        return Job(
            self.domain,
            c.name,
            c.phases,
            r,
            self.spec.seed,
            start,
            details=self.details,
            folder=self.index,
            fingerprint=fingerprint,
        )

    def todo(self) -> list[Job]:
        """The unfinished jobs that can start now, run by run."""
        spec = self.spec
        return [
            self._job(c, r) for r in range(spec.runs) for c in spec.configs if self._ready(c, r)
        ]

    def follow_up(self, record: RunRecord) -> list[Job]:
        """The runs that start from this one's Q-library and can go now."""
        return [
            self._job(c, record.run)
            for c in self._dependants.get(record.config, [])
            if self._ready(c, record.run)
        ]

    def write(self, done: JobResult) -> None:
        """Write a returned run: its Q-library, then its record (from any thread); a library
        other runs start from is read back here too, off the thread that runs the jobs."""
        rec = done.record
        _write_run(self.out, rec, done.library)
        waiting = [
            c for c in self._dependants.get(rec.config, []) if (c.name, rec.run) not in self.done
        ]
        if waiting:  # what _job would read from the disk, read now
            self._read_back[(rec.config, rec.run)] = QLibrary.load(
                _lib_path(self.out, rec.config, rec.run)
            )

    def finish(self, done: JobResult) -> RunRecord:
        """Count a written run finished (its dependants can start)."""
        rec = done.record
        self.done[(rec.config, rec.run)] = rec
        return rec

    def result(self, seconds: float, interrupted: bool) -> ExperimentResult:
        """The finished runs (these and the ones found on resume) as a result."""
        runs: dict[str, list[RunRecord]] = {c.name: [] for c in self.spec.configs}
        for (name, _r), res in sorted(self.done.items()):
            runs[name].append(res)
        return ExperimentResult(
            self.spec, self.out, runs, seconds, interrupted, earlier_seconds=self.earlier_seconds
        )


def _earlier_seconds(folder: Path) -> float:
    """The wall seconds ``timing.json`` holds from earlier sessions; a damaged one is said so
    on stderr (those sessions' time is then not counted), never silently reset."""
    path = folder / "timing.json"
    try:
        data: object = json.loads(read_regular_text(path, MAX_SMALL_RECORD_BYTES))
    except FileNotFoundError:
        return 0.0
    except (OSError, ValueError, RecursionError) as exc:
        reason = str(exc) if isinstance(exc, FileRefused) else "not valid JSON"
    else:
        value = data.get("seconds") if isinstance(data, dict) else None
        if isinstance(value, int | float) and _is_seconds(value):
            return float(value)
        reason = f"seconds is {value!r}"
    print(
        f"{path} is damaged ({reason}): the wall time of the earlier sessions is not counted "
        "in the new one",
        file=sys.stderr,
    )
    return 0.0


def _is_seconds(value: object) -> bool:
    """A wall time: a finite number ≥ 0 (not a boolean)."""
    return (
        isinstance(value, int | float)
        and not isinstance(value, bool)
        and math.isfinite(value)
        and value >= 0
    )


def track_folders(tracker: Tracker, folders: Sequence[ExperimentFolder]) -> None:
    """Prepare ``--tensorboard`` for these folders: their jobs send trial details back, each
    folder's TR-trees are logged once, and runs finished in an earlier session without a log
    are logged from their records (steps and cap flags: their details were not kept)."""
    for f in folders:
        f.details = True
        goals = [p.goal for c in f.spec.configs for p in c.phases]
        tracker.log_trees(f.domain.load(), goals, f.track_as)
        for (name, run), rec in sorted(f.done.items()):
            if not tracker.logged(name, run, f.track_as):
                library = QLibrary.load(_lib_path(f.out, name, run))
                evaluation = Evaluation(f.domain.load(), library, f.spec.seed)
                tracker.log_run(rec, f.spec.config(name).phases, (), f.track_as, evaluation)


_COMPILED_FOR: weakref.WeakSet[ExperimentFolder] = weakref.WeakSet()
"""Folders whose compiled code :func:`compile_folders` has loaded (their runs' need not again)."""


def compile_folders(folders: Sequence[ExperimentFolder]) -> float:
    """Compile (or load) what the folders' unfinished runs run compiled, once, before any bar
    starts: the seconds it took (:func:`rltops.studies.jobs.compile_ahead`)."""
    folders = [f for f in folders if f not in _COMPILED_FOR]
    engines = [p.config.engine for f in folders for c in f.spec.configs for p in c.phases]
    texts = {job.domain for f in folders for job in f.todo()}
    seconds = compile_ahead(engines, [text.load() for text in texts]) if texts else 0.0
    _COMPILED_FOR.update(folders)
    return seconds


def run_folders(
    folders: Sequence[ExperimentFolder],
    dispatch: Dispatch,
    on_job: Callable[[ExperimentFolder, RunRecord], None] | None = None,
    tracker: Tracker | None = None,
) -> bool:
    """Run what is left of several experiment folders as one set of jobs; whether interrupted.

    Each finished run is written into its folder as it returns, logged to ``tracker`` (in
    this process, from its record); then ``on_job(folder, record)``.  One pool (or one Ray
    instance) for them all.
    """
    by_index = {f.index: f for f in folders}
    if len(by_index) != len(folders):
        raise ValueError("every folder run together needs its own index")

    def finished(done: JobResult) -> None:
        folder = by_index[done.folder]
        rec = folder.finish(done)
        if tracker is not None:
            phases = folder.spec.config(rec.config).phases
            evaluation = Evaluation(folder.domain.load(), done.library, folder.spec.seed)
            tracker.log_run(rec, phases, done.trials, folder.track_as, evaluation)
        if on_job is not None:
            on_job(folder, rec)

    def follow_up(done: JobResult) -> list[Job]:
        return by_index[done.folder].follow_up(done.record)

    todo = [job for f in folders for job in f.todo()]
    if not todo:
        return False
    compile_folders(folders)  # before local workers fork (done already by the callers here)

    def write(done: JobResult) -> None:
        by_index[done.folder].write(done)

    outcome = run_jobs(
        job_body.run_job,
        todo,
        dispatch=dispatch,
        on_done=finished,
        follow_up=follow_up,
        write=write,
    )
    return outcome.interrupted


def run_experiment(
    spec: ExperimentSpec,
    out: str | os.PathLike[str],
    *,
    jobs: int | None = None,
    resume: bool = False,
    progress: bool | None = None,
    plot: bool = True,
    on_job: Callable[[RunRecord], None] | None = None,
    backend: Backend | str = DEFAULT_BACKEND,
    address: str | None = None,
    tensorboard: str | os.PathLike[str] | None = None,
) -> ExperimentResult:
    """Run every (configuration, run) not yet finished in ``out``, then write the reports.

    Without ``resume`` an ``out`` that already holds results of another
    experiment definition is refused rather than mixed.  ``progress``: one bar
    per configuration on stderr (``None``: when stderr is a terminal).  Ctrl-C
    or SIGTERM stops it: the reports cover the finished runs, ``interrupted`` set.
    ``backend``/``address``: where the runs go (:class:`rltops.studies.jobs.Dispatch`);
    the numbers do not depend on it, nor on ``jobs``.  ``tensorboard``: a folder where each
    run is logged as it finishes (:mod:`rltops.studies.tracking`); the results are the same.
    """
    dispatch = Dispatch(Backend(backend), jobs, address)
    if resume and not (Path(out) / "experiment.toml").is_file():
        raise UsageError(
            f"--resume {out}: there is no experiment to finish there (no experiment.toml); "
            "start one with --out"
        )
    tracker = None if tensorboard is None else Tracker(tensorboard)
    folder = ExperimentFolder(spec, out, resume=resume)
    if tracker is not None:
        track_folders(tracker, [folder])
    start = time.perf_counter()
    compiling = compile_folders([folder])  # before the bars: out of their ETA
    bars = {
        c.name: progress_bar(
            f"{spec.name} {c.name:>4s} {c.label[:28]:28s}",
            spec.runs,
            progress,
            initial=sum(1 for (n, _r) in folder.done if n == c.name),
            position=i,
        )
        for i, c in enumerate(spec.configs)
    }

    def finished(_folder: ExperimentFolder, res: RunRecord) -> None:
        bars[res.config].update(1)
        if on_job is not None:
            on_job(res)

    painter = Painter() if plot else None  # imports matplotlib while the runs go
    try:
        try:
            interrupted = run_folders([folder], dispatch, finished, tracker)
        finally:
            for bar in bars.values():  # in the definition's order
                bar.close()
        result = folder.result(time.perf_counter() - start, interrupted)
        result.compile_seconds = compiling
        with interrupts_deferred():  # the reports agree with each other: written together
            result.files = write_reports(result, plot=plot, painter=painter)
    finally:
        folder.close()  # its lock: held until the reports are written
        if painter is not None:
            painter.close()
    return result


def _learner_params(config: ExecutorConfig) -> dict[str, ParamValue]:
    """The learner's parameters as its manifest describes them, β and γ apart."""
    _, described = learner_settings(config.learner, **config.learner_kwargs())
    return {
        k: v
        for k, v in described.items()
        if k not in ("name", "beta", "gamma") and not isinstance(v, str)
    }


def _phase_definition(p: PhaseSpec) -> dict[str, Any]:
    """What a phase's results depend on, from the settings table: every setting marked
    ``always`` (learner parameters with their defaults: a changed default is a different
    experiment), those marked ``changed`` only where they are not the default (older folders
    still match), none marked ``never`` (the engine)."""
    entry: dict[str, Any] = {"goal": p.goal, "trials": p.trials, "record": p.record}
    for x in LEARNING:
        value = getattr(p.config, x.name)
        if x.fingerprint is Fingerprint.NEVER:
            continue
        if x.fingerprint is Fingerprint.CHANGED and x.check(
            str(value) if x.kind == "choice" else value
        ) == x.check(x.default):
            continue
        if x.kind == "params":
            entry["params"] = _learner_params(p.config)
        else:
            entry[x.name] = str(value) if x.kind == "choice" else value
    return entry


def _definition_text(spec: ExperimentSpec) -> str:
    """What identifies an experiment's results: its definition with the overrides applied,
    and the version of the random draws that produced them (TOML, written with tomli-w)."""
    import tomli_w

    configs: list[dict[str, Any]] = []
    for c in spec.configs:
        entry: dict[str, Any] = {"name": c.name, "label": c.label}
        if c.start_from:
            entry["start_from"] = c.start_from
        entry["phases"] = [_phase_definition(p) for p in c.phases]
        configs.append(entry)
    document = {
        "title": spec.title,
        "name": spec.name,
        "domain": spec.domain_path,
        "runs": spec.runs,
        "seed": spec.seed,
        "draws": DRAWS,
        "configs": configs,
    }
    return f"# {spec.title}\n" + tomli_w.dumps(document)


FINGERPRINT = "fingerprint.json"
"""In a results folder: hashes of what its runs depend on (:func:`_fingerprint`)."""

_RESULTS = ("trials.csv", "summary.json", "runs", "qlib", "timing.json")
"""Files and folders that mark a folder as holding results."""

_CHANGES = {
    "rltops": "the rltops version",
    "draws": "the random draws of rltops",
    "domain": "the domain (its text, a file it imports or a layout it reads)",
    "definition": "the experiment definition (its file or the command-line overrides)",
}


def _digest(text: str | bytes) -> str:
    data = text.encode("utf-8") if isinstance(text, str) else text
    return hashlib.sha256(data).hexdigest()


def _fingerprint(definition: str, domain: Domain, domain_text: str) -> dict[str, Any]:
    """Hashes of everything an experiment's runs depend on: rltops's version and draws, the
    domain's canonical text (imports resolved) and the files its environment names, and the
    definition with its overrides (learner parameters, defaults included)."""
    from rltops import __version__

    parts = [domain_text.encode("utf-8")]
    env = domain.environment
    base = Path(domain.path).parent
    for key, value in env.params if env is not None else ():
        if isinstance(value, str) and value and "\0" not in value:
            try:  # regular files only: a FIFO or /dev/zero is passed over, never read
                parts += [key.encode("utf-8"), read_regular(base / value, MAX_DEFINITION_BYTES)]
            except (OSError, ValueError):
                continue
    return {
        "rltops": __version__,
        "draws": DRAWS,
        "domain": _digest(b"\0".join(parts)),
        "definition": _digest(definition),
    }


def _check_same(folder: Path, existing: str, text: str, fingerprint: Mapping[str, Any]) -> None:
    """Refuse to continue the runs in ``folder`` unless they depend on what this run would,
    naming what changed (a folder from before fingerprints: its definition text is compared)."""
    try:
        old = json.loads(_read_record(folder / FINGERPRINT, MAX_SMALL_RECORD_BYTES))
    except FileNotFoundError:
        old = None
    except (OSError, ValueError, RecursionError):
        old = {}
    if old is None:
        if existing != text:
            raise _refuse_mixing(folder, existing)
        return
    if not isinstance(old, dict):
        old = {}
    changed = [
        f"{what} ({old[key]} → {fingerprint[key]})" if key == "rltops" and key in old else what
        for key, what in _CHANGES.items()
        if old.get(key) != fingerprint[key]
    ]
    if changed:
        raise UsageError(
            f"{folder} holds runs of another experiment: since they began, "
            f"{'; '.join(changed)} changed, so they cannot be mixed; use another --out"
        )
    if existing != text:  # experiment.toml edited by hand, or written by another rltops
        raise _refuse_mixing(folder, existing)


def _refuse_mixing(folder: Path, existing: str) -> UsageError:
    """Why results in ``folder`` cannot be continued by ``spec``: other draws, or another
    definition."""
    try:
        draws = tomllib.loads(existing).get("draws")
    except tomllib.TOMLDecodeError:
        draws = None
    if draws != DRAWS:
        return UsageError(
            f"{folder} holds results of an earlier rltops whose random draws differ "
            f"(draws {draws or 1}, now {DRAWS}): they cannot be mixed; use another --out"
        )
    return UsageError(
        f"{folder} holds results of a different experiment definition; use another --out"
    )


# ---------------------------------------------------------------------------
# reports


def config_summary(result: ExperimentResult, config: ConfigSpec) -> dict[str, Any]:
    """The figures of one configuration's table row (:mod:`rltops.studies.metrics`'s, and the
    curve's shape: cumulative steps, plateau, settled and converged trials)."""
    steps = result.recorded_steps(config.name)
    out: dict[str, Any] = {
        "config": config.name,
        "label": config.label,
        "runs": int(steps.shape[0]),
    }
    if steps.size == 0:
        return out
    n_trials = steps.shape[1]
    out["trials"] = n_trials
    out |= curve_figures(steps)
    cum = np.cumsum(steps, axis=1)
    for t in (200, 400):
        if n_trials >= t:
            out[f"cumulative_{t}_mean"] = float(cum[:, t - 1].mean())
    out[f"cumulative_{n_trials}_mean"] = float(cum[:, -1].mean())
    out["capped_trials"] = result.capped(config.name)
    out["capped_recorded_trials"] = result.capped(config.name, recorded_only=True)
    out |= _curve_shape(steps)
    greedy = result.greedy(config.name)
    if greedy:
        optimal = greedy[0].mean_optimal_all
        out["optimal_mean_trial_length"] = optimal
        out["converged_trial"] = _first_within(steps, 1.1 * optimal)
        out |= greedy_figures(greedy)
    out |= held_out_figures(result.held_out(config.name))
    return out


def _moving(steps: np.ndarray) -> tuple[np.ndarray, int]:
    """The mean trial length over runs, smoothed over 20 trials, and the window."""
    mean_len = steps.mean(axis=0)
    window = min(20, steps.shape[1])
    return np.convolve(mean_len, np.ones(window) / window, mode="valid"), window


def _first_within(steps: np.ndarray, bound: float) -> int | None:
    """The first trial where the smoothed mean length is within ``bound``."""
    moving, window = _moving(steps)
    within = np.nonzero(moving <= bound)[0]
    return int(within[0] + window) if within.size else None


def _curve_shape(steps: np.ndarray) -> dict[str, Any]:
    """The ε-greedy plateau (the mean length over the last 100 trials) and the trial the
    smoothed curve first comes within 10 % of it."""
    plateau = float(steps.mean(axis=0)[-min(100, steps.shape[1]) :].mean())
    return {"plateau_mean_length": plateau, "settled_trial": _first_within(steps, 1.1 * plateau)}


def write_reports(
    result: ExperimentResult, *, plot: bool = True, painter: Painter | None = None
) -> list[Path]:
    """``trials.csv``, ``summary.json``, ``table.md``, ``timing.json`` and ``graph1.png/.svg``."""
    spec = result.spec
    folder = result.out
    files = [folder / "trials.csv", folder / "summary.json", folder / "table.md"]
    trials = _trials_csv(result)  # every report made before any is written
    rows = [config_summary(result, c) for c in spec.configs]
    unfinished = {r["config"]: spec.runs - int(r["runs"]) for r in rows if r["runs"] < spec.runs}
    summary: dict[str, Any] = {
        "experiment": spec.name,
        "title": spec.title,
        "domain": spec.domain_path,
        "runs": spec.runs,
        "seed": spec.seed,
        "interrupted": result.interrupted,
        **({"unfinished_runs": unfinished} if unfinished else {}),
        "configs": rows,
        "paper": dict(spec.paper),
    }
    ratio = _first20_ratio(result, spec)
    if ratio is not None:
        summary["first_20_ratio"] = ratio
    ordering = ordering_check(result)
    if ordering:
        summary["ordering"] = ordering
    texts = [trials, json.dumps(summary, indent=2) + "\n", _table(spec, rows, ratio, ordering)]
    for path, text in zip(files, texts, strict=True):
        atomic_write_text(path, text)
    # wall time apart: summary.json is the same bytes on every backend and worker count
    timing: dict[str, float] = {"seconds": round(result.earlier_seconds + result.seconds, 3)}
    if result.earlier_seconds:  # a resumed experiment: every session counts
        timing["this_session"] = round(result.seconds, 3)
    timing["compile_seconds"] = round(result.compile_seconds, 3)  # of this session's seconds
    atomic_write_text(folder / "timing.json", json.dumps(timing) + "\n")
    if plot:
        low, high = min(int(r["runs"]) for r in rows), max(int(r["runs"]) for r in rows)
        runs = str(spec.runs) if low == spec.runs else f"{low}–{high} of {spec.runs}"
        if low == high < spec.runs:
            runs = f"{low} of {spec.runs}"
        title = f"{spec.title}\nmean of {runs} runs, 95 % bands"
        recorded = [result.recorded_steps(c.name) for c in spec.configs]
        curves = [np.cumsum(s, axis=1) if s.size else s for s in recorded]
        labels = [f"({c.name}) {c.label}" for c in spec.configs]
        draw = painter.plot_graph if painter is not None else plot_graph
        files.extend(draw(curves, labels, title, folder / "graph1"))
        if spec.curve == "steps":
            files.extend(plot_steps(recorded, labels, title, folder / "steps"))
    return files


def _trials_csv(result: ExperimentResult) -> str:
    """``trials.csv``: one row per recorded trial.  The text fields of a phase (the
    configuration and the goal, quoted by :mod:`csv` where they need it) are formatted once;
    its trials' numbers follow as plain integers, which never need quoting."""
    table = io.StringIO()
    writer = csv.writer(table, lineterminator="\n")
    writer.writerow(["config", "run", "phase", "goal", "trial", "steps", "capped"])
    for c in result.spec.configs:
        for run in sorted(result.runs.get(c.name, []), key=_run_no):
            for i, ph in enumerate(run.phases):
                head = io.StringIO()
                csv.writer(head, lineterminator="\n").writerow(
                    (csv_text(c.name), run.run, i, csv_text(ph.goal))
                )
                prefix = head.getvalue()[:-1] + ","
                table.write(
                    "".join(
                        f"{prefix}{n},{s},{1 if f else 0}\n"
                        for n, (s, f) in enumerate(zip(ph.steps, ph.capped, strict=False), 1)
                    )
                )
    return table.getvalue()


def _first20_ratio(result: ExperimentResult, spec: ExperimentSpec) -> dict[str, Any] | None:
    """Monolithic / modular first-20-trial steps with a bootstrap-free delta-method 95 % CI."""
    pair = spec.paper.get("ratio_configs")
    if not isinstance(pair, list) or len(pair) != 2:
        return None
    a = result.recorded_steps(str(pair[0]))
    b = result.recorded_steps(str(pair[1]))
    if a.size == 0 or b.size == 0:
        return None
    fa = a[:, :20].sum(axis=1).astype(float)
    fb = b[:, :20].sum(axis=1).astype(float)
    r = fa.mean() / fb.mean()
    # delta method on the ratio of two independent means
    rel = math.sqrt((standard_error(fa) / fa.mean()) ** 2 + (standard_error(fb) / fb.mean()) ** 2)
    return {
        "numerator": str(pair[0]),
        "denominator": str(pair[1]),
        "ratio": r,
        "ci95": [r * math.exp(-1.96 * rel), r * math.exp(1.96 * rel)],
        "paper": spec.paper.get("first_20_ratio"),
    }


def _getter(key: str, digits: int = 0) -> Callable[[dict[str, Any]], str]:
    return lambda row: _fmt(row.get(key), digits)


def _capped_cell(row: Mapping[str, Any]) -> str:
    """Capped trials of the recorded phases, and of all phases when an unrecorded one had some."""
    recorded, every = row.get("capped_recorded_trials"), row.get("capped_trials")
    if recorded is None or recorded == every:
        return _fmt(every)
    return f"{_fmt(recorded)} ({_fmt(every)} in all phases)"


def ordering_check(result: ExperimentResult) -> list[dict[str, Any]]:
    """Test the claimed order of the final cumulative steps (``paper.ordering``), pair by pair.

    For each neighbouring pair (higher, lower) of the claim: the difference of
    the mean cumulative steps at the last trial, its 95 % interval (normal
    approximation, unpaired standard errors), and a verdict — ``holds`` when
    the interval is above zero, ``reversed`` when below, ``unresolved`` when it
    contains zero.  ``runs_needed`` estimates how many runs per configuration
    would put the interval clear of zero at the measured difference.
    """
    claim = result.spec.paper.get("ordering")
    if not isinstance(claim, list):
        return []
    finals: dict[str, np.ndarray] = {}
    for name in map(str, claim):
        steps = result.recorded_steps(name)
        if steps.size:
            finals[name] = steps.sum(axis=1).astype(float)
    out: list[dict[str, Any]] = []
    names = [str(n) for n in claim]
    for hi, lo in itertools.pairwise(names):
        if hi not in finals or lo not in finals:
            continue
        a, b = finals[hi], finals[lo]
        diff = float(a.mean() - b.mean())
        se = math.sqrt(standard_error(a) ** 2 + standard_error(b) ** 2)
        low, high = diff - 1.96 * se, diff + 1.96 * se
        verdict = "holds" if low > 0 else "reversed" if high < 0 else "unresolved"
        runs = min(len(a), len(b))
        needed = None
        if diff != 0 and se > 0:
            needed = math.ceil(runs * (1.96 * se / abs(diff)) ** 2)
        out.append(
            {
                "higher": hi,
                "lower": lo,
                "difference": diff,
                "ci95": [low, high],
                "verdict": verdict,
                "runs": runs,
                "runs_needed": needed,
            }
        )
    return out


def _fmt(value: Any, digits: int = 0) -> str:
    if value is None:
        return "—"
    if isinstance(value, float):
        return f"{value:,.{digits}f}"
    return f"{value:,}" if isinstance(value, int) else str(value)


Column = tuple[str, Callable[[dict[str, Any]], str]]
"""A column of ``table.md``: its heading and how a configuration's row fills it."""


def _columns(spec: ExperimentSpec, rows: list[dict[str, Any]]) -> list[Column]:
    """``table.md``'s columns after the first 20 trials: those the rows have figures for."""
    paper_first = spec.paper.get("first_20", {})
    last = max((int(r.get("trials", 0)) for r in rows), default=0)
    checkpoints = sorted({t for t in (200, 400) if t < last} | ({last} if last else set()))
    tabular = any("optimal_mean_trial_length" in r for r in rows)
    columns: list[Column] = []
    if isinstance(paper_first, dict) and paper_first:
        columns.append(("paper", lambda r: _fmt(paper_first.get(r["config"]))))
    columns += [(f"cumulative @{cp}", _getter(f"cumulative_{cp}_mean")) for cp in checkpoints]
    if tabular:
        columns.append(("converged (20-trial mean ≤ 1.1 × optimal)", _getter("converged_trial")))
    columns += [
        ("settled (≤ 1.1 × plateau)", _getter("settled_trial")),
        (f"last-{_shown_trials(rows)} mean length", _getter("last_20_mean_length", 1)),
    ]
    if tabular:
        columns += [
            ("optimal", _getter("optimal_mean_trial_length", 1)),
            ("greedy / optimal", _getter("greedy_ratio", 2)),
        ]
    if any("held_out_reached_mean" in r for r in rows):
        columns += [
            ("greedy: held-out starts reached", _getter("held_out_reached_mean", 1)),
            ("greedy length", _getter("held_out_mean_length", 1)),
        ]
    columns.append(("capped", _capped_cell))
    return columns


def _shown_trials(rows: list[dict[str, Any]]) -> int:
    """How many trials the first-20 and last-20 figures cover: 20, or all of them in a study of
    fewer (the headings say what was shown)."""
    counts = [int(r["trials"]) for r in rows if isinstance(r.get("trials"), int) and r["trials"]]
    return min([FIRST_TRIALS, *counts])


def _rows_table(rows: list[dict[str, Any]], columns: list[Column]) -> list[str]:
    """The table itself: one line per configuration."""
    first = f"first {_shown_trials(rows)} trials (mean ± s.e.)"
    out = [
        f"| config | | {first} | " + " | ".join(h for h, _ in columns) + " |",
        "| --- | --- | ---: |" + " ---: |" * len(columns),
    ]
    for r in rows:
        if "first_20_mean" not in r:
            out.append(
                f"| {markdown_cell(r['config'])} | {markdown_cell(r['label'])} | "
                "(no finished runs) |" + " |" * len(columns)
            )
            continue
        cells = " | ".join(cell(r) for _, cell in columns)
        out.append(
            f"| {markdown_cell(r['config'])} | {markdown_cell(r['label'])} | "
            f"{_fmt(r['first_20_mean'])} ± {_fmt(r['first_20_se'])} "
            f"| {cells} |"
        )
    return out


def _ratio_lines(ratio: dict[str, Any] | None) -> list[str]:
    """The first-20-trial ratio with its interval, and the paper's."""
    if ratio is None:
        return []
    lo, hi = ratio["ci95"]
    paper = ratio.get("paper")
    return [
        "",
        f"First-20-trial ratio {ratio['numerator']}/{ratio['denominator']}: "
        f"**{ratio['ratio']:.2f}** (95 % CI {lo:.2f}–{hi:.2f})"
        + (f"; paper: {paper}" if paper is not None else "")
        + ".",
    ]


def _ordering_lines(ordering: Sequence[Mapping[str, Any]]) -> list[str]:
    """The claimed order's verdicts, pair by pair."""
    if not ordering:
        return []
    out = [
        "",
        "Claimed order of the cumulative steps at the last trial, pair by pair "
        "(difference of means, 95 % CI):",
        "",
    ]
    for o in ordering:
        lo, hi = o["ci95"]
        need = o["runs_needed"]
        extra = ""
        if o["verdict"] == "unresolved" and o["difference"] < 0:
            extra = "; the measured difference goes against the claim, within noise"
        elif o["verdict"] == "unresolved" and need is not None:
            extra = f"; about {need:,} runs would resolve a difference this size"
        out.append(
            f"- {o['higher']} > {o['lower']}: {o['difference']:+,.0f} "
            f"({lo:+,.0f} to {hi:+,.0f}) — **{o['verdict']}** at {o['runs']} runs{extra}"
        )
    return out


def _table(
    spec: ExperimentSpec,
    rows: list[dict[str, Any]],
    ratio: dict[str, Any] | None,
    ordering: Sequence[Mapping[str, Any]] = (),
) -> str:
    """``table.md``: the title, what the figures cover, the table, the ratio, the order, notes."""
    finished = [int(r.get("runs", 0)) for r in rows]
    runs = f"{spec.runs} runs per configuration"
    if any(n < spec.runs for n in finished):  # interrupted: say what the figures cover
        each = ", ".join(f"{r['config']} {int(r.get('runs', 0))}" for r in rows)
        runs = f"{spec.runs} runs per configuration asked for, finished: {each}"
    out = [
        f"# {markdown_cell(spec.title)}",
        "",
        f"{runs}, seed {spec.seed}; steps are primitive actions.",
        "",
    ]
    out += _rows_table(rows, _columns(spec, rows))
    out += _ratio_lines(ratio)
    out += _ordering_lines(ordering)
    notes = spec.paper.get("notes")
    if isinstance(notes, list):
        out += ["", *[f"- {n}" for n in notes]]
    return "\n".join(out) + "\n"
