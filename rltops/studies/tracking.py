"""Experiment tracking: TensorBoard event files of finished runs (``--tensorboard DIR``).

The one module that imports ``tensorboardX`` (the ``track`` extra), lazily.  Every
event file is written in the driver's process from a run's finished record — never
in a worker — so what is logged does not depend on ``--jobs`` or the backend, and
logging changes no result (``trials.csv`` is the same bytes with or without it).

Layout under ``DIR``: one folder per run, ``DIR/<where>/<config>/run-NNN`` (``<where>``:
empty for ``learn`` and an experiment, ``point-NNN`` for a sweep's points), and the
TR-tree of every goal once in ``DIR/<where>/trtree``.  A run's folder is written whole
(:func:`rltops.fileio.atomic_write_folder`): a crash leaves each finished run's log
complete, and a run logged again replaces its folder.  What each tag means:
docs/tracking.md.
"""

from __future__ import annotations

import os
import re
import struct
import tempfile
import time
from collections.abc import Callable, Iterable, Sequence
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

import numpy as np

from rltops.envs import is_tabular, make_environment
from rltops.errors import RltopsError, UsageError
from rltops.exec.core import TrialRecord
from rltops.exec.factory import make_executor
from rltops.fileio import atomic_write_folder, writable_folder
from rltops.learning import QLibrary
from rltops.model import Domain, condition_holds
from rltops.studies.job import PhaseSpec
from rltops.studies.jobs import keyed_seed
from rltops.studies.records import PhaseRecord, RunRecord

__all__ = [
    "GREEDY_STARTS",
    "TREE_FOLDER",
    "Evaluation",
    "Tracker",
    "clean_tag",
    "require_tensorboard",
    "run_folder",
    "top_statistics",
]

TREE_FOLDER = "trtree"
"""The folder (beside the configurations') holding each goal's TR-tree picture."""

TREE_NODES = 400
"""The most nodes a pictured TR-tree is grown to (a bigger tree is cut there, and says so)."""

TREE_SECONDS = 10.0
"""The most seconds the pictured tree's planning takes (then it is cut there, and says so)."""

GREEDY_STARTS = 20
"""Greedy episodes per run that the per-TOP figures (success, duration) are measured on."""
_INVALID_TAG = re.compile(r"[^-/\w.]")


def clean_tag(text: str) -> str:
    """``text`` as TensorBoard accepts a tag: every character other than a letter, a digit,
    ``-``, ``_``, ``.`` and ``/`` becomes ``_`` (``go(2,4)`` → ``go_2_4_``)."""
    return _INVALID_TAG.sub("_", text)


def require_tensorboard() -> Any:
    """The ``tensorboardX`` module, or a one-line error saying how to install it."""
    try:
        import tensorboardX
    except ImportError:
        raise UsageError("--tensorboard needs tensorboardX: pip install 'rltops[track]'") from None
    return tensorboardX


def run_folder(root: str | os.PathLike[str], config: str, run: int, where: str = "") -> Path:
    """Where run ``run`` of ``config`` is logged under ``root``."""
    base = Path(root) / where if where else Path(root)
    return base / config / f"run-{run:03d}"


@dataclass(frozen=True)
class _Scalar:
    tag: str
    value: float
    step: int


def _phase_group(record: RunRecord, index: int, phase: PhaseRecord) -> str:
    """The tags' group of a phase: ``trial`` for a one-phase run, else ``phaseN-GOAL``."""
    if len(record.phases) == 1:
        return "trial"
    return clean_tag(f"phase{index}-{phase.goal}")


def _exploration(spec: PhaseSpec) -> dict[str, float]:
    """The phase's exploration settings as logged: ε, and a temperature where the
    configuration has one."""
    out = {"epsilon": float(spec.config.epsilon)}
    temperature = getattr(spec.config, "temperature", None)  # Boltzmann choice where above 0
    if isinstance(temperature, int | float) and temperature > 0:
        out["temperature"] = float(temperature)
    return out


def _trial_scalars(
    group: str, phase: PhaseRecord, spec: PhaseSpec, trials: Sequence[TrialRecord]
) -> list[_Scalar]:
    """One phase's scalars per trial (step: the trial's number in ``trials.csv``)."""
    out: list[_Scalar] = []
    explore = [(f"{group}/{k}", v) for k, v in _exploration(spec).items()]
    tops = sorted({name for t in trials for name in t.tops_used})
    acted = [(name, f"{group}/acted.{clean_tag(name)}") for name in tops]
    steps_tag, capped_tag = f"{group}/steps", f"{group}/capped"
    reward_tag, successes_tag = f"{group}/reward", f"{group}/successes"
    failures_tag, used_tag = f"{group}/failures", f"{group}/tops_used"
    for n, (steps, capped) in enumerate(zip(phase.steps, phase.capped, strict=True), 1):
        out.append(_Scalar(steps_tag, float(steps), n))
        out.append(_Scalar(capped_tag, 1.0 if capped else 0.0, n))
        out.extend(_Scalar(tag, v, n) for tag, v in explore)
        if not trials:
            continue
        t = trials[n - 1]
        out.append(_Scalar(reward_tag, float(t.successes - t.failures), n))
        out.append(_Scalar(successes_tag, float(t.successes), n))
        out.append(_Scalar(failures_tag, float(t.failures), n))
        out.append(_Scalar(used_tag, float(len(t.tops_used)), n))
        used = set(t.tops_used)
        out.extend(_Scalar(tag, 1.0 if name in used else 0.0, n) for name, tag in acted)
    return out


def _end_scalars(group: str, phase: PhaseRecord) -> list[_Scalar]:
    """The phase's greedy evaluation, logged once at its last trial."""
    last = len(phase.steps)
    out: list[_Scalar] = []
    g = phase.greedy
    if g is not None:
        out.append(
            _Scalar(f"{group}/greedy_reached", g.reached / g.states if g.states else 0.0, last)
        )
        out.append(_Scalar(f"{group}/greedy_ratio", g.ratio, last))
        out.append(_Scalar(f"{group}/greedy_mean_length", g.mean_length, last))
    h = phase.held_out
    if h is not None:
        out.append(_Scalar(f"{group}/held_out_reached", h.reached / h.episodes, last))
        out.append(_Scalar(f"{group}/held_out_mean_length", h.mean_length, last))
    return out


@dataclass
class _TopCounts:
    activations: int = 0
    successes: int = 0
    steps: int = 0


def _copied(library: QLibrary) -> QLibrary:
    """An independent copy of ``library`` (TRQ's goal values too): adopting it for an
    evaluation leaves the run's own library as it was."""
    twin = QLibrary(m.copy() for m in library)
    for goal, values in library.goals.items():
        mine = twin.goal_values(goal)
        mine.modules = {name: m.copy() for name, m in values.modules.items()}
        mine.plan = dict(values.plan)
    return twin


def top_statistics(
    domain: Domain, phase: PhaseSpec, library: QLibrary, rng: np.random.Generator, env: Any
) -> dict[str, _TopCounts]:
    """Each TOP's activations in :data:`GREEDY_STARTS` greedy episodes (ε = 0, ties to the
    first action, each at most as long as the world has states) of a finished run's library,
    from starts ``env`` draws with ``rng``: how many ended where the TOP's post-condition
    holds (whatever node took over there), and the steps those successful ones took.  A
    tabular world only."""
    executor = make_executor(domain, phase.goal, env, phase.config, library=_copied(library), rng=0)
    tops = {t.name: t for t in executor.tops}
    counts: dict[str, _TopCounts] = {}
    for _ in range(GREEDY_STARTS):
        start = env.reset(rng, avoid=executor.goal.condition)
        path = executor.greedy_episode(start, max_steps=env.n_states, ties="first")
        i = 0
        while i < len(path.tops):
            name, j = path.tops[i], i
            while j < len(path.tops) and path.tops[j] == name:
                j += 1
            top = tops.get(name)
            if top is not None:
                c = counts.setdefault(name, _TopCounts())
                c.activations += 1
                if condition_holds(top.post, env.state_atoms(path.states[j])):
                    c.successes += 1
                    c.steps += j - i
            i = j
    return counts


def _top_scalars(group: str, step: int, counts: dict[str, _TopCounts]) -> list[_Scalar]:
    """The per-TOP figures of :func:`top_statistics`, at the phase's last trial."""
    out: list[_Scalar] = []
    for name in sorted(counts):
        c, tag = counts[name], f"{group}/top.{clean_tag(name)}"
        out.append(_Scalar(f"{tag}.success", c.successes / c.activations, step))
        out.append(_Scalar(f"{tag}.activations", float(c.activations), step))
        if c.successes:  # steps to the post-condition: a failed activation has none
            out.append(_Scalar(f"{tag}.duration", c.steps / c.successes, step))
    return out


@dataclass(frozen=True)
class Evaluation:
    """What the per-TOP figures of a run need beyond its record: the domain, the run's final
    library and the study's seed."""

    domain: Domain
    library: QLibrary
    seed: int


def _split(record: RunRecord, trials: Sequence[TrialRecord]) -> list[Sequence[TrialRecord]]:
    """Each phase's trial details: a job returns them for its recorded phases, in order."""
    out: list[Sequence[TrialRecord]] = []
    at = 0
    for ph in record.phases:
        if ph.record and trials:
            out.append(trials[at : at + len(ph.steps)])
            at += len(ph.steps)
        else:
            out.append(())
    if trials and at != len(trials):
        raise ValueError(f"{len(trials)} trial records for {at} recorded trials")
    return out


def _settings_text(record: RunRecord, phases: Sequence[PhaseSpec]) -> str:
    """The run's phases and settings as Markdown, for the run's text tab."""
    lines = [f"**{record.config}**, run {record.run}", ""]
    for i, (spec, ph) in enumerate(zip(phases, record.phases, strict=True)):
        shown = ", ".join(f"{k} = {v}" for k, v in asdict(spec.config).items())
        lines.append(f"- phase {i}: goal `{ph.goal}`, {len(ph.steps)} trials: {shown}")
    return "\n".join(lines)


def _png_size(png: bytes) -> tuple[int, int]:
    """Width and height from a PNG's header."""
    width, height = struct.unpack(">II", png[16:24])
    return int(width), int(height)


class _EventFile:
    """One event file written as it is filled, synchronously (tensorboardX's own
    ``EventsWriter``: the file version first, then one event per call)."""

    def __init__(self, tb: Any, folder: str) -> None:
        from tensorboardX.event_file_writer import EventsWriter

        self._tb = tb
        self._events = EventsWriter(os.path.join(folder, "events"))

    def summary(self, summary: Any, step: int) -> None:
        """One event holding ``summary`` at ``step``."""
        from tensorboardX.proto.event_pb2 import Event

        self._events.write_event(Event(wall_time=time.time(), step=step, summary=summary))

    def scalars(self, scalars: Sequence[_Scalar]) -> None:
        """The scalars, one event per step (every value of that step in it)."""
        from tensorboardX.proto.summary_pb2 import Summary

        by_step: dict[int, list[Any]] = {}
        for x in scalars:
            by_step.setdefault(x.step, []).append(Summary.Value(tag=x.tag, simple_value=x.value))
        for step, values in by_step.items():
            self.summary(Summary(value=values), step)

    def text(self, tag: str, text: str) -> None:
        """Markdown text under ``tag`` (TensorBoard's text tab), at step 0."""
        self.summary(self._tb.summary.text(tag, text), 0)

    def close(self) -> None:
        """Flush the file to disk and close it."""
        self._events.close()


class Tracker:
    """Writes each finished run's TensorBoard event file, and each goal's TR-tree once."""

    def __init__(self, root: str | os.PathLike[str]) -> None:
        """Check that tensorboardX is there and ``root`` writable, before any run starts."""
        self._tb = require_tensorboard()
        self.root = writable_folder(root, "--tensorboard")
        self._worlds: dict[tuple[str, str], Any] = {}

    def _write(self, folder: Path, fill: Callable[[_EventFile], None]) -> None:
        """An event file made by ``fill`` in a scratch folder (the system's temporary one: a
        killed process leaves nothing TensorBoard would read under the root), then put at
        ``folder`` whole."""
        with tempfile.TemporaryDirectory(prefix="rltops-tb-") as scratch:
            events = _EventFile(self._tb, scratch)
            try:
                fill(events)
            finally:
                events.close()
            files = {p.name: p.read_bytes() for p in Path(scratch).iterdir() if p.is_file()}
        atomic_write_folder(folder, files)

    def _world(self, domain: Domain) -> Any:
        """The tabular world of ``domain`` the per-TOP figures are measured in, made once."""
        key = (domain.path, domain.name)
        env = self._worlds.get(key)
        if env is None:
            env = self._worlds[key] = make_environment(domain)
        return env

    def _evaluated(
        self, record: RunRecord, phases: Sequence[PhaseSpec], evaluation: Evaluation | None
    ) -> list[_Scalar]:
        """The per-TOP figures of the run's last phase, where its greedy evaluation ran (a
        world that knows its distances) and its final library came back."""
        if evaluation is None or not phases or record.phases[-1].greedy is None:
            return []
        env = self._world(evaluation.domain)
        if not is_tabular(env):
            return []
        seed = keyed_seed(evaluation.seed, f"tracking {record.config}", record.run)
        rng = np.random.default_rng(seed)
        counts = top_statistics(evaluation.domain, phases[-1], evaluation.library, rng, env)
        group = _phase_group(record, len(record.phases) - 1, record.phases[-1])
        return _top_scalars(group, len(record.phases[-1].steps), counts)

    def logged(self, config: str, run: int, where: str = "") -> bool:
        """Whether run ``run`` of ``config`` already has its log (a resumed study's)."""
        return run_folder(self.root, config, run, where).is_dir()

    def log_run(
        self,
        record: RunRecord,
        phases: Sequence[PhaseSpec],
        trials: Sequence[TrialRecord] = (),
        where: str = "",
        evaluation: Evaluation | None = None,
    ) -> Path:
        """Log one finished run: its scalars per trial (with ``trials``, the job's trial
        details, also reward and the TOPs that acted), its greedy evaluation and (with
        ``evaluation``) each TOP's success and duration under the final greedy policy."""
        details = _split(record, trials)
        scalars: list[_Scalar] = []
        for i, (ph, spec) in enumerate(zip(record.phases, phases, strict=True)):
            group = _phase_group(record, i, ph)
            scalars += _trial_scalars(group, ph, spec, details[i])
            scalars += _end_scalars(group, ph)
        scalars += self._evaluated(record, phases, evaluation)
        text = _settings_text(record, phases)

        def fill(events: _EventFile) -> None:
            events.text("settings", text)
            events.scalars(scalars)

        folder = run_folder(self.root, record.config, record.run, where)
        self._write(folder, fill)
        return folder

    def log_trees(self, domain: Domain, goals: Iterable[str], where: str = "") -> Path | None:
        """Each goal's TR-tree once: a picture where Graphviz can draw it, and its text form
        (the universal tree, cut at :data:`TREE_NODES` nodes or :data:`TREE_SECONDS`);
        ``None`` when already logged."""
        from rltops.planning import Status, build_tree
        from rltops.render import render_bytes, render_text, to_dot

        folder = (self.root / where if where else self.root) / TREE_FOLDER
        if folder.is_dir():
            return None
        trees = [
            (goal, build_tree(domain, goal, max_nodes=TREE_NODES, timeout=TREE_SECONDS))
            for goal in dict.fromkeys(goals)
        ]

        def fill(events: _EventFile) -> None:
            from tensorboardX.proto.summary_pb2 import Summary

            for goal, tree in trees:
                tag = f"trtree/{clean_tag(goal)}"
                status = tree.result.status
                cut = {
                    Status.LIMIT_REACHED: f" (cut at {TREE_NODES} nodes)",
                    Status.TIMEOUT: f" (cut after {TREE_SECONDS:g} s of planning)",
                }.get(status, "")
                text = f"TR-tree of {domain.name}:{goal}{cut}\n\n" + render_text(tree)
                events.text(tag, "    " + text.replace("\n", "\n    "))  # Markdown: verbatim
                try:
                    png = render_bytes(to_dot(tree, title=f"{domain.name}: {goal}"), "png")
                except RltopsError:  # no Graphviz here: the text form alone
                    continue
                width, height = _png_size(png)
                image = Summary.Image(
                    height=height, width=width, colorspace=4, encoded_image_string=png
                )
                events.summary(Summary(value=[Summary.Value(tag=tag, image=image)]), 0)

        self._write(folder, fill)
        return folder
