"""Sweeps: one experiment definition run at every point of a grid (and/or a list) of settings.

A sweep file (TOML) names an experiment definition — a file, a shipped name,
or an inline ``[experiment]`` table — the configurations to keep, overrides
for every point, and the points::

    name = "sweep_max_segment"
    experiment = "paper.toml"          # relative to this file, or a shipped name
    only = ["1a", "1b"]
    runs = 20
    learner = "c-trace"

    [grid]                             # every combination of these
    "params.max_segment" = [2, 5, 10, 20, 50, 100]

    [[points]]                         # and these, one by one
    learner = "q"

    [plot]
    x = "params.max_segment"
    metric = "steps"

A setting (an axis) is ``learner``, ``params.NAME`` (a learner parameter),
``beta``, ``gamma``, ``epsilon``, ``step_cap``, ``reselect``, ``mode``,
``starts``, ``engine``, ``layout`` (the gridworld's), ``domain``, ``seed``, ``runs`` or
``trials``.  Each point is an experiment of its own, run in
``points/NNN/`` by :class:`~rltops.studies.experiment.ExperimentFolder` — so it
has the seeds, files and resume of ``rltops experiment`` — and every point's
runs go through one job runner together.  The sweep then writes one tidy
``results.csv`` (a row per point × configuration × run, every setting a
column), ``summary.md`` (means and 95 % intervals per point) and a plot of a
metric against a setting with 95 % bands.
"""

from __future__ import annotations

import csv
import io
import itertools
import json
import math
import os
import time
import tomllib
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any, cast

import numpy as np

from rltops.errors import RltopsError, UsageError
from rltops.exec.settings import LEARNING, SettingError, check_params
from rltops.exec.settings import SETTINGS as TABLE
from rltops.exec.settings import setting as table_setting
from rltops.fileio import (
    LOCK_NAME,
    FileRefused,
    atomic_write_text,
    folder_lock,
    is_regular,
    read_regular_text,
    remove_leftovers,
    writable_folder,
)
from rltops.learning.learners import ParamValue
from rltops.resources import shipped_experiments, shipped_sweep, shipped_sweeps
from rltops.studies.cells import csv_text, markdown_cell
from rltops.studies.experiment import (
    MAX_DEFINITION_BYTES,
    ExperimentFolder,
    ExperimentResult,
    ExperimentSpec,
    RunRecord,
    check_keys,
    check_name,
    compile_folders,
    file_error,
    find_definition,
    label_text,
    parse_experiment,
    read_definition,
    run_folders,
    track_folders,
    with_overrides,
    write_reports,
)
from rltops.studies.jobs import (
    DEFAULT_BACKEND,
    Backend,
    Dispatch,
    interrupts_deferred,
    progress_bar,
)
from rltops.studies.metrics import PASS_RATIO, run_figures
from rltops.studies.tracking import Tracker

__all__ = [
    "METRICS",
    "SETTINGS",
    "SweepResult",
    "SweepSpec",
    "load_sweep",
    "parse_sweep",
    "run_sweep",
    "sweep_rows",
    "with_sweep_overrides",
    "write_sweep_reports",
]

Value = str | int | float | bool
"""A setting's value at one point."""

SETTINGS = (
    *(x.key for x in TABLE if x.kind != "params"),
    "layout",
    "domain",
)
"""The settings a sweep can vary: every setting of the table (:mod:`rltops.exec.settings`),
``params.NAME`` for every learner parameter, and the world's ``layout`` (a gridworld's) and
``domain``."""

METRICS = (
    "steps",
    "first_20",
    "last_20_mean_length",
    "capped",
    "greedy_reached",
    "greedy_fail",
    "greedy_ratio",
    "greedy_pass",
)
"""Per run: steps of the recorded trials, of their first 20, the mean length of their last 20,
capped trials; greedy evaluation (tabular worlds): states reached, states not within 3 × their
BFS distance, greedy over BFS path length, and 1 when no state fails and the ratio is at most
:data:`PASS_RATIO` (issue 4's bar), else 0."""


_OVERRIDES = ("runs", "trials", "seed", "learner", "params")
_PER_POINT = tuple(
    x.name for x in LEARNING if x.name not in ("learner", "learner_params", "engine")
)
"""The learning settings a point sets in every phase as they are (the learner and the engine
go through :func:`with_overrides`, learner parameters are merged)."""
_TOP_KEYS = {"name", "title", "experiment", "only", "grid", "points", "plot"}
_TOP_KEYS |= set(_OVERRIDES) | set(SETTINGS)
_PLOT_KEYS = {"x", "metric", "log_x"}


@dataclass(frozen=True)
class SweepSpec:
    """A parsed sweep: the base experiment and the settings of every point."""

    name: str
    title: str
    base: ExperimentSpec
    points: tuple[tuple[tuple[str, Value], ...], ...]
    axes: tuple[str, ...]
    plot_x: str | None = None
    plot_metric: str = "steps"
    log_x: bool = False
    base_dir: str = "."
    fixed: tuple[tuple[str, Value], ...] = ()
    """Settings the file gives for every point (a point's own win)."""

    def settings(self, index: int) -> tuple[tuple[str, Value], ...]:
        """Every setting of point ``index``: the fixed ones, then its own."""
        return (*self.fixed, *self.points[index])

    def point_dir(self, out: str | os.PathLike[str], index: int) -> Path:
        """Where point ``index`` runs: ``OUT/points/NNN``."""
        return Path(out) / "points" / f"{index:03d}"

    def experiments(self) -> list[ExperimentSpec]:
        """Every point's experiment, its own ``runs`` and ``trials`` applied (layouts not yet
        written): what the sweep will run, for sizing it before it starts."""
        return [
            _point_spec(self, i, self.settings(i), check_only=True) for i in range(len(self.points))
        ]


def _value(path: str, where: str, value: Any) -> Value:
    """A setting's value through the table's one validator (``where`` ends with its name;
    a learner parameter is a number or true/false, ``layout`` and ``domain`` strings)."""
    parts = where.split(".")
    name = parts[-1]
    try:
        if "params" in parts[:-1]:
            return cast(Value, check_params({name: value}, ".".join(parts[:-1]))[0][1])
        if name in ("layout", "domain"):
            if not isinstance(value, str):
                raise SettingError(f"{where} must be a string, got {value!r}")
            return value
        return cast(Value, table_setting(name).check(value, where))
    except SettingError as exc:
        raise file_error(path, str(exc)) from None


def _setting(path: str, where: str, name: str) -> str:
    if name in SETTINGS or (name.startswith("params.") and len(name) > len("params.")):
        return name
    known = ", ".join((*SETTINGS, "params.NAME"))
    raise file_error(path, f"{where}: unknown setting {name!r} (settings: {known})")


def parse_sweep(text: str, path: str = "<sweep>") -> SweepSpec:
    """Read a sweep definition; every mistake is a one-line :class:`UsageError`."""
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise file_error(path, f"not valid TOML: {exc}") from None
    except RecursionError:
        raise file_error(path, "not valid TOML: nested too deeply") from None
    check_keys(path, "the sweep", data, _TOP_KEYS)
    for key in ("name", "experiment"):
        if key not in data:
            raise file_error(path, f"missing `{key}`")
    check_name(path, "name", data["name"], text)
    here = Path(path).parent
    base = _base_experiment(data["experiment"], path, here)
    overrides: dict[str, Any] = {
        k: data[k] if k == "params" else _value(path, k, data[k]) for k in _OVERRIDES if k in data
    }
    if "params" in overrides:
        if not isinstance(overrides["params"], dict):
            raise file_error(path, "`params` must be a table of learner parameters")
        overrides["params"] = tuple(
            (str(k), cast(ParamValue, _value(path, f"params.{k}", v)))
            for k, v in overrides["params"].items()
        )
    only = data.get("only")
    if only is not None and (
        not isinstance(only, list) or not only or not all(isinstance(n, str) for n in only)
    ):
        raise file_error(path, "`only` must be a non-empty list of configuration names")
    if "title" in data:
        label_text(path, "title", data["title"])
    try:
        base = with_overrides(base, only=[str(n) for n in only] if only else None, **overrides)
    except RltopsError as exc:
        raise file_error(path, str(exc)) from None
    points = _points(data, path)
    axes = tuple(dict.fromkeys(k for p in points for k, _ in p))
    fixed = tuple(
        (k, _value(path, k, data[k])) for k in SETTINGS if k in data and k not in _OVERRIDES
    )
    plot = data.get("plot", {})
    if not isinstance(plot, dict):
        raise file_error(path, "`plot` must be a table")
    check_keys(path, "plot", plot, _PLOT_KEYS)
    if not isinstance(plot.get("log_x", False), bool):
        raise file_error(
            path, f"plot.log_x must be true or false (no quotes), not {plot['log_x']!r}"
        )
    if not isinstance(plot.get("metric", ""), str):
        raise file_error(path, f"plot.metric must be a string, not {plot['metric']!r}")
    plot_x = plot.get("x", axes[0] if axes else None)
    if plot_x is not None and plot_x not in axes:
        raise file_error(
            path, f"plot.x {plot_x!r} is not a setting the sweep varies ({', '.join(axes)})"
        )
    metric = str(plot.get("metric", "steps"))
    if metric not in METRICS:
        raise file_error(path, f"plot.metric {metric!r} is not one of {', '.join(METRICS)}")
    spec = SweepSpec(
        str(data["name"]),
        str(data.get("title", data["name"])),
        base,
        points,
        axes,
        None if plot_x is None else str(plot_x),
        metric,
        bool(plot.get("log_x", False)),
        str(here.resolve()),
        fixed,
    )
    for i in range(len(points)):  # every point's settings checked before anything runs
        _point_spec(spec, i, spec.settings(i), check_only=True)
    return spec


def _base_experiment(raw: Any, path: str, here: Path) -> ExperimentSpec:
    if isinstance(raw, dict):  # an inline definition, paths relative to the sweep file
        import tomli_w

        return parse_experiment(tomli_w.dumps(raw), f"{path} [experiment]", str(here))
    if not isinstance(raw, str) or not raw:
        raise file_error(
            path, "`experiment` must be a file, a shipped name or an [experiment] table"
        )
    beside = here / raw
    found = beside if beside.is_file() else find_definition(raw)
    return parse_experiment(read_definition(found), str(found))


MAX_SWEEP_POINTS = 10_000
"""Points a sweep may have (its grid's product plus its listed points): counted from the axes'
lengths before a single point is made, so a 10⁸-point grid is one line, not 5 GB."""


def _points(data: Mapping[str, Any], path: str) -> tuple[tuple[tuple[str, Value], ...], ...]:
    grid = data.get("grid", {})
    if not isinstance(grid, dict):
        raise file_error(path, "`grid` must be a table of setting = [values]")
    axes: list[tuple[str, list[Value]]] = []
    for name, values in grid.items():
        where = f"grid.{name}"
        _setting(path, where, name)
        if not isinstance(values, list) or not values:
            raise file_error(path, f"{where} must be a non-empty array of values")
        axes.append((name, [_value(path, where, v) for v in values]))
    listed = data.get("points", [])
    count = math.prod(len(vals) for _, vals in axes) if axes else 0
    count += len(listed) if isinstance(listed, list) else 0
    if count > MAX_SWEEP_POINTS:
        sizes = " × ".join(f"{len(vals):,}" for _, vals in axes) or "0"
        raise file_error(
            path,
            f"the sweep has {count:,} points (grid {sizes}, and "
            f"{len(listed) if isinstance(listed, list) else 0:,} listed), more than the "
            f"{MAX_SWEEP_POINTS:,} a sweep may have: use fewer values per axis, or split it",
        )
    points: list[tuple[tuple[str, Value], ...]] = []
    if axes:
        names = [n for n, _ in axes]
        for combo in itertools.product(*(vals for _, vals in axes)):
            points.append(tuple(zip(names, combo, strict=True)))
    if not isinstance(listed, list):
        raise file_error(path, "`points` must be an array of tables ([[points]])")
    for i, raw in enumerate(listed):
        where = f"points[{i}]"
        if not isinstance(raw, dict) or not raw:
            raise file_error(path, f"{where} must be a table of settings")
        flat: list[tuple[str, Value]] = []
        for name, value in raw.items():
            if name == "params" and isinstance(value, dict):
                flat += [
                    (f"params.{k}", _value(path, f"{where}.params.{k}", v))
                    for k, v in value.items()
                ]
            else:
                flat.append((_setting(path, where, name), _value(path, f"{where}.{name}", value)))
        points.append(tuple(flat))
    if not points:
        raise file_error(path, "no points: give a [grid] or [[points]]")
    return tuple(points)


def load_sweep(path: str | os.PathLike[str]) -> SweepSpec:
    """Read the sweep file at ``path``, or the shipped sweep of that name (``sweep_max_segment``)."""
    p = Path(path)
    if not p.is_file() and p.suffix == "" and len(p.parts) == 1:
        if p.name in shipped_sweeps():
            p = shipped_sweep(p.name)
        elif p.name in shipped_experiments():
            raise UsageError(
                f"{p.name} is an experiment, not a sweep: run it with `rltops experiment {p.name}`"
            )
    if not p.is_file():
        raise UsageError(f"no sweep file {p} (shipped sweeps: {', '.join(shipped_sweeps())})")
    return parse_sweep(read_definition(p), str(p))


def with_sweep_overrides(sweep: SweepSpec, **settings: Any) -> SweepSpec:
    """The same sweep with command-line overrides (settings of the table by name, ``None``
    leaves one alone) for every point: a point's own settings win."""
    return replace(sweep, base=with_overrides(sweep.base, **settings))


# ---------------------------------------------------------------------------
# one point


def _point_spec(
    sweep: SweepSpec,
    index: int,
    point: Sequence[tuple[str, Value]],
    folder: Path | None = None,
    *,
    check_only: bool = False,
) -> ExperimentSpec:
    """The experiment of one point: the base with the point's settings applied."""
    settings = dict(point)
    where = f"point {index:03d} ({_label(point)})"
    spec = sweep.base
    try:
        # checked by the table as the file was read, and again by with_overrides
        whole = ("runs", "trials", "seed", "learner", "engine")
        given: dict[str, Any] = {k: settings[k] for k in whole if k in settings}
        spec = with_overrides(spec, **given)
        if "learner" in settings:  # the base's parameters stay where they still apply
            spec = _merge_params(spec, sweep.base)
        params = tuple(
            (k.removeprefix("params."), cast(ParamValue, v))
            for k, v in point
            if k.startswith("params.")
        )
        plain: dict[str, Value] = {k: settings[k] for k in _PER_POINT if k in settings}
        spec = _set_phases(spec, params, plain)
    except (RltopsError, ValueError) as exc:
        raise UsageError(f"{where}: {exc}") from None
    if "domain" in settings:
        spec = replace(
            spec, domain_path=str((Path(sweep.base_dir) / str(settings["domain"])).resolve())
        )
    if "layout" in settings and not check_only:
        assert folder is not None
        spec = replace(
            spec,
            domain_path=str(_with_layout(spec.domain_path, str(settings["layout"]), sweep, folder)),
        )
    return spec


def _merge_params(spec: ExperimentSpec, base: ExperimentSpec) -> ExperimentSpec:
    """After a learner change, keep the base's parameters for phases whose learner is the same."""
    configs = []
    for c, b in zip(spec.configs, base.configs, strict=True):
        phases = []
        for p, bp in zip(c.phases, b.phases, strict=True):
            if p.config.learner == bp.config.learner:
                p = replace(p, config=replace(p.config, learner_params=bp.config.learner_params))
            phases.append(p)
        configs.append(replace(c, phases=tuple(phases)))
    return replace(spec, configs=tuple(configs))


def _set_phases(
    spec: ExperimentSpec, params: tuple[tuple[str, ParamValue], ...], plain: Mapping[str, Value]
) -> ExperimentSpec:
    """Every phase with the point's learner parameters merged in and its other settings set."""
    if not params and not plain:
        return spec
    configs = []
    for c in spec.configs:
        phases = []
        for p in c.phases:
            merged = dict(p.config.learner_params)
            merged.update(params)
            cfg = replace(p.config, learner_params=tuple(merged.items()), **plain)  # type: ignore[arg-type]
            phases.append(replace(p, config=cfg))
        configs.append(replace(c, phases=tuple(phases)))
    return replace(spec, configs=tuple(configs))


def _with_layout(domain_path: str, layout: str, sweep: SweepSpec, folder: Path) -> Path:
    """The domain with its gridworld's layout replaced, written as ``domain.tops`` in ``folder``."""
    from rltops.lang import load
    from rltops.lang.format import format_domain

    domain = load(domain_path)
    env = domain.environment
    if env is None or env.name != "gridworld":
        raise UsageError(f"layout: {domain_path} is not a gridworld domain")
    beside = Path(sweep.base_dir) / layout
    value = str(beside.resolve()) if beside.is_file() else layout
    params = (*((k, v) for k, v in env.params if k != "layout"), ("layout", value))
    changed = replace(domain, environment=replace(env, params=params))
    target = folder / "domain.tops"
    folder.mkdir(parents=True, exist_ok=True)
    text = format_domain(changed)
    if not is_regular(target) or read_regular_text(target, MAX_DEFINITION_BYTES) != text:
        atomic_write_text(target, text)
    return target.resolve()


def _label(point: Sequence[tuple[str, Value]]) -> str:
    return ", ".join(f"{k}={_cell(v)}" for k, v in point)


def _cell(value: Value | None) -> str:
    if value is None:
        return ""
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, float) and math.isnan(value):
        return ""
    return str(value)


# ---------------------------------------------------------------------------
# running


@dataclass
class SweepResult:
    """Every point's experiment result, in point order; ``interrupted`` when Ctrl-C stopped it."""

    sweep: SweepSpec
    out: Path
    points: list[ExperimentResult]
    seconds: float
    interrupted: bool = False
    compile_seconds: float = 0.0
    """Of ``seconds``, those spent compiling (or loading) compiled code before the runs began."""
    files: list[Path] = field(default_factory=list)


def _read_marker(marker: Path) -> str:
    """``sweep.toml`` of a results folder: a regular file, read within a bound (a FIFO or a
    device there is a one-line error naming it)."""
    try:
        return read_regular_text(marker, MAX_DEFINITION_BYTES)
    except (FileRefused, UnicodeDecodeError) as exc:
        raise UsageError(f"{marker}: cannot be read back ({exc})") from None


def _sweep_text(sweep: SweepSpec) -> str:
    """What identifies a sweep's results: its points (each point's folder records the rest)."""
    import tomli_w

    document = {
        "name": sweep.name,
        "title": sweep.title,
        "experiment": sweep.base.name,
        "points": [{k: v for k, v in p} for p in sweep.points],
    }
    return f"# {sweep.title}\n" + tomli_w.dumps(document)


def run_sweep(
    sweep: SweepSpec,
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
) -> SweepResult:
    """Run every point's unfinished runs (one job runner for all), then write the reports.

    ``on_job(record)`` after each run is written.  Ctrl-C or SIGTERM: the
    reports cover the finished runs, ``interrupted`` set; ``resume`` finishes.
    ``tensorboard``: log each run as it finishes, point ``i``'s under ``point-NNN``
    (:mod:`rltops.studies.tracking`).
    """
    dispatch = Dispatch(Backend(backend), jobs, address)
    tracker = None if tensorboard is None else Tracker(tensorboard)
    folder = Path(out)
    marker = folder / "sweep.toml"
    text = _sweep_text(sweep)
    if resume and not marker.is_file():
        raise UsageError(
            f"--resume {folder}: there is no sweep to finish there (no sweep.toml); "
            "start one with --out"
        )
    writable_folder(folder)
    with folder_lock(folder, "--out"):  # held for the whole sweep: a second writer refused
        remove_leftovers(folder, depth=4)  # temporaries of a writer killed mid-write
        has_runs = any((folder / "points").glob("*/runs/*/run-*.json"))
        if marker.is_file() and has_runs:  # with no finished run (a failed start) nothing to mix
            if _read_marker(marker) != text:
                raise UsageError(f"{folder} holds results of a different sweep; use another --out")
            if not resume:
                raise UsageError(
                    f"{folder} already holds results: pass --resume {folder} to finish them"
                )
        elif not marker.is_file() and any(p.name != LOCK_NAME for p in folder.iterdir()):
            raise UsageError(f"{folder} holds files that are not a sweep's; use another --out")
        atomic_write_text(marker, text)
        folders = []
        for i in range(len(sweep.points)):
            where = sweep.point_dir(folder, i)
            spec = _point_spec(sweep, i, sweep.settings(i), where)
            folders.append(ExperimentFolder(spec, where, resume=resume, index=i, lock=False))
            folders[-1].track_as = f"point-{i:03d}"
        if tracker is not None:
            track_folders(tracker, folders)
        total = sum(f.spec.runs * len(f.spec.configs) for f in folders)
        start = time.perf_counter()
        compiling = compile_folders(folders)  # before the bar: out of its ETA
        with progress_bar(
            sweep.name, total, progress, initial=sum(len(f.done) for f in folders)
        ) as bar:

            def finished(_f: ExperimentFolder, rec: RunRecord) -> None:
                bar.update(1)
                if on_job is not None:
                    on_job(rec)

            interrupted = run_folders(folders, dispatch, finished, tracker)
        seconds = time.perf_counter() - start
        results = [f.result(seconds, interrupted) for f in folders]
        for res in results:
            res.compile_seconds = compiling
        with interrupts_deferred():  # the reports agree with each other: written together
            for res in results:
                res.files = write_reports(res, plot=False)
            result = SweepResult(sweep, folder, results, seconds, interrupted, compiling)
            result.files = write_sweep_reports(result, plot=plot)
        return result


# ---------------------------------------------------------------------------
# reports


def _run_metrics(rec: RunRecord) -> dict[str, Value | None]:
    """A run's figures (:func:`rltops.studies.metrics.run_figures`) over its recorded phases,
    evaluated greedily at the last one."""
    greedy = [ph.greedy for ph in rec.phases if ph.record and ph.greedy is not None]
    capped = sum(sum(ph.capped) for ph in rec.phases if ph.record)
    return dict(run_figures(rec.recorded_steps, capped, greedy[-1] if greedy else None))


def sweep_rows(result: SweepResult) -> tuple[list[str], list[dict[str, Value | None]]]:
    """``results.csv``'s columns and rows: one per point × configuration × run."""
    params = sorted(
        {
            k
            for res in result.points
            for c in res.spec.configs
            for p in c.phases
            for k, _ in p.config.learner_params
        }
    )
    fixed = ["point", "config", "label", "run", "seed", "trials", "learner", "beta", "gamma"]
    fixed += ["epsilon", "step_cap", "reselect", "mode", "starts", "trq"]
    named = dict.fromkeys((*(k for k, _ in result.sweep.fixed), *result.sweep.axes))
    extra = [a for a in named if a not in fixed and not a.startswith("params.")]
    columns = [*fixed, *[f"params.{k}" for k in params], *extra, *METRICS]
    rows: list[dict[str, Value | None]] = []
    for i, res in enumerate(result.points):
        settings = dict(result.sweep.settings(i))
        for c in res.spec.configs:
            last = [p for p in c.phases if p.record][-1]
            cfg = last.config
            learner_params = dict(cfg.learner_params)
            for rec in sorted(res.runs.get(c.name, []), key=lambda r: r.run):
                row: dict[str, Value | None] = {
                    "point": i,
                    "config": c.name,
                    "label": c.label,
                    "run": rec.run,
                    "seed": res.spec.seed,
                    "trials": sum(p.trials for p in c.phases if p.record),
                    "learner": str(cfg.learner),
                    "beta": cfg.beta,
                    "gamma": cfg.gamma,
                    "epsilon": cfg.epsilon,
                    "step_cap": cfg.step_cap,
                    "reselect": str(cfg.reselect),
                    "mode": str(cfg.mode),
                    "starts": str(cfg.starts),
                    "trq": cfg.trq,
                }
                row.update({f"params.{k}": learner_params.get(k) for k in params})
                row.update({a: settings.get(a) for a in extra})
                row.update(_run_metrics(rec))
                rows.append(row)
    return columns, rows


def _mean_ci(values: Sequence[float]) -> tuple[float, float]:
    """Mean and the 95 % half-width (normal approximation; 0 for one value)."""
    a = np.asarray(values, dtype=float)
    if a.size < 2:
        return float(a.mean()), 0.0
    return float(a.mean()), float(1.96 * a.std(ddof=1) / math.sqrt(a.size))


def _grouped(
    result: SweepResult, rows: Sequence[Mapping[str, Value | None]], metric: str
) -> list[tuple[int, str, list[float]]]:
    """(point, configuration, the metric's values over its runs), in point then definition order."""
    out = []
    for i, res in enumerate(result.points):
        for c in res.spec.configs:
            values = [
                float(cast(float, r[metric]))
                for r in rows
                if r["point"] == i
                and r["config"] == c.name
                and r[metric] is not None
                and not (isinstance(r[metric], float) and math.isnan(cast(float, r[metric])))
            ]
            out.append((i, c.name, values))
    return out


_DIGITS = {
    "last_20_mean_length": 1,
    "capped": 1,
    "greedy_reached": 1,
    "greedy_fail": 1,
    "greedy_ratio": 2,
}
"""Decimals shown in ``summary.md`` (0 for the others)."""


def _summary_md(result: SweepResult, rows: Sequence[Mapping[str, Value | None]]) -> str:
    sweep = result.sweep
    axes = list(sweep.axes)
    lines = [
        f"# {markdown_cell(sweep.title)}",
        "",
        f"Experiment {sweep.base.name}; {len(sweep.points)} points. Each cell: mean ± 95 % "
        "half-width over the runs (normal approximation); steps are primitive actions of the "
        f"recorded trials; `greedy_pass`: runs with no state failing and a ratio ≤ {PASS_RATIO}; "
        "`max steps` is the worst run's.",
        "",
    ]
    if result.interrupted:
        lines += ["**Interrupted**: the figures cover the finished runs only.", ""]
    shown = [m for m in METRICS if any(r[m] is not None for r in rows)]
    head = ["point", *axes, "config", "runs", *shown, "max steps"]
    lines += [
        "| " + " | ".join(head) + " |",
        "|" + " --- |" * (len(axes) + 2) + " ---: |" * (len(shown) + 2),
    ]
    groups = {m: _grouped(result, rows, m) for m in shown}
    settings = [dict(sweep.points[i]) for i in range(len(sweep.points))]
    for k, (i, config, _values) in enumerate(groups["steps"]):
        runs = len(_values)
        shown_settings = [markdown_cell(_cell(settings[i].get(a))) for a in axes]
        cells = [f"{i:03d}", *shown_settings, markdown_cell(config), str(runs)]
        for m in shown:
            values = groups[m][k][2]
            if not values:
                cells.append("—")
                continue
            if m == "greedy_pass":  # runs meeting the bar, of the runs
                cells.append(f"{sum(values):.0f}/{len(values)}")
                continue
            mean, half = _mean_ci(values)
            digits = _DIGITS.get(m, 0)
            cells.append(f"{mean:,.{digits}f} ± {half:,.{digits}f}")
        cells.append(f"{max(_values):,.0f}" if _values else "—")
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


def write_sweep_reports(result: SweepResult, *, plot: bool = True) -> list[Path]:
    """``results.csv``, ``summary.md``, ``timing.json`` and (with matplotlib) the plot."""
    columns, rows = sweep_rows(result)
    buf = io.StringIO()
    writer = csv.DictWriter(buf, fieldnames=columns, lineterminator="\n")
    writer.writeheader()
    for row in rows:
        writer.writerow(
            {k: csv_text(v) if isinstance(v, str) else _cell(v) for k, v in row.items()}
        )
    folder = result.out
    files = [folder / "results.csv", folder / "summary.md"]
    atomic_write_text(files[0], buf.getvalue())
    atomic_write_text(files[1], _summary_md(result, rows))
    atomic_write_text(
        folder / "timing.json",
        json.dumps(
            {
                "seconds": round(result.seconds, 3),
                "compile_seconds": round(result.compile_seconds, 3),
            }
        )
        + "\n",
    )
    sweep = result.sweep
    if plot and sweep.plot_x is not None:
        files.extend(_plot(result, rows))
    return files


def _plot(result: SweepResult, rows: Sequence[Mapping[str, Value | None]]) -> list[Path]:
    """The metric against ``plot.x``: one line per configuration and combination of the other
    settings, with 95 % bands."""
    from rltops.render.plots import plot_sweep

    sweep = result.sweep
    x = cast(str, sweep.plot_x)
    others = [a for a in sweep.axes if a != x]
    series: dict[str, tuple[list[Value], list[float], list[float]]] = {}
    settings = [dict(p) for p in sweep.points]
    for i, config, values in _grouped(result, rows, sweep.plot_metric):
        if not values or x not in settings[i]:
            continue
        rest = ", ".join(f"{a}={_cell(settings[i].get(a))}" for a in others if a in settings[i])
        label = result.points[i].spec.config(config).label + (f" ({rest})" if rest else "")
        xs, means, halves = series.setdefault(f"{config}|{label}", ([], [], []))
        mean, half = _mean_ci(values)
        xs.append(settings[i][x])
        means.append(mean)
        halves.append(half)
    curves = [(key.split("|", 1)[1], xs, m, h) for key, (xs, m, h) in series.items()]
    title = f"{sweep.title}\nmean of the runs, 95 % bands"
    stem = result.out / f"{sweep.plot_metric}_vs_{x.replace('.', '_')}"
    return plot_sweep(
        curves, x, sweep.plot_metric.replace("_", " "), title, stem, log_x=sweep.log_x
    )
