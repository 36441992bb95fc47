"""What a finished run leaves: its phases' trials and evaluations (``runs/<config>/run-NNN.json``).

:class:`RunRecord` is what a job returns and what an experiment folder keeps per
(configuration, run); its JSON form is read back on ``--resume``, also as earlier
versions wrote it, after :func:`checked_run` has checked every field of it against the run
the slot's configuration would write.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import asdict, dataclass, fields
from typing import Any

from rltops.exec.continuous import GreedySuccess
from rltops.studies.metrics import GreedySummary

__all__ = ["PhaseRecord", "PhaseShape", "RecordError", "RunRecord", "checked_run"]


@dataclass(frozen=True)
class PhaseRecord:
    """One finished phase of a run: its goal, every trial's steps and cap flag, its greedy summary."""

    goal: str
    record: bool
    steps: tuple[int, ...]
    capped: tuple[bool, ...]
    greedy: GreedySummary | None = None
    held_out: GreedySuccess | None = None
    """Continuous worlds: greedy episodes from held-out starts at the phase's end."""

    def to_json(self) -> dict[str, Any]:
        """The phase as it is stored in ``run-NNN.json``."""
        out: dict[str, Any] = {
            "goal": self.goal,
            "record": self.record,
            "steps": list(self.steps),
            "capped": [int(c) for c in self.capped],
            "greedy": None if self.greedy is None else asdict(self.greedy),
        }
        if self.held_out is not None:  # absent from run files of tabular worlds, as before
            h = self.held_out
            length = None if math.isnan(h.mean_length) else h.mean_length
            out["held_out"] = {"episodes": h.episodes, "reached": h.reached, "mean_length": length}
        return out

    @classmethod
    def from_json(cls, data: Mapping[str, Any]) -> PhaseRecord:
        """A phase read back from :meth:`to_json`'s form."""
        greedy = data["greedy"]
        held = data.get("held_out")
        held_out = None
        if held is not None:
            length = held["mean_length"]
            held_out = GreedySuccess(
                int(held["episodes"]),
                int(held["reached"]),
                float("nan") if length is None else float(length),
            )
        return cls(
            str(data["goal"]),
            bool(data["record"]),
            tuple(int(n) for n in data["steps"]),
            tuple(bool(c) for c in data["capped"]),
            None if greedy is None else GreedySummary(**greedy),
            held_out,
        )


@dataclass(frozen=True)
class RunRecord:
    """One finished (configuration, run): what ``runs/<config>/run-NNN.json`` holds."""

    config: str
    run: int
    seconds: float
    phases: tuple[PhaseRecord, ...]
    fingerprint: str = ""
    """What the run depends on, hashed (:meth:`ExperimentFolder.run_fingerprint`); ``""``: unknown."""

    def to_json(self) -> dict[str, Any]:
        """The run as it is stored in ``run-NNN.json`` (``json.dumps`` of this, one line)."""
        out: dict[str, Any] = {
            "config": self.config,
            "run": self.run,
            "seconds": self.seconds,
            "phases": [ph.to_json() for ph in self.phases],
        }
        if self.fingerprint:
            out["fingerprint"] = self.fingerprint
        return out

    @classmethod
    def from_json(cls, data: Mapping[str, Any]) -> RunRecord:
        """A run read back from :meth:`to_json`'s form (also as written by earlier versions)."""
        return cls(
            str(data["config"]),
            int(data["run"]),
            float(data["seconds"]),
            tuple(PhaseRecord.from_json(ph) for ph in data["phases"]),
            str(data.get("fingerprint", "")),
        )

    def __getitem__(self, key: str) -> Any:
        """``record["run"]``: the JSON fields, for callers written when runs were dicts."""
        return self.to_json()[key]

    @property
    def recorded_steps(self) -> list[int]:
        """The steps of the recorded phases, one after the other: this run's curve."""
        return [n for ph in self.phases if ph.record for n in ph.steps]


class RecordError(ValueError):
    """A run file that does not hold what this slot's run would have written (one line)."""


@dataclass(frozen=True)
class PhaseShape:
    """What a phase of a run must hold: its goal, record flag, number of trials, step cap."""

    goal: str
    record: bool
    trials: int
    step_cap: int


def _is_int(value: object) -> bool:
    return isinstance(value, int) and not isinstance(value, bool)


def _is_number(value: object) -> bool:
    return isinstance(value, int | float) and not isinstance(value, bool)


def _need(ok: bool, message: str) -> None:
    if not ok:
        raise RecordError(message)


def _check_greedy(greedy: object, where: str) -> None:
    """A greedy summary: its six fields, counts whole and within each other, lengths ≥ 0."""
    _need(isinstance(greedy, dict), f"{where}greedy is not an object")
    assert isinstance(greedy, dict)
    names = [f.name for f in fields(GreedySummary)]
    _need(sorted(greedy) == sorted(names), f"{where}greedy has fields {sorted(greedy)}")
    counts = [greedy["states"], greedy["reached"], greedy["within_3x"]]
    _need(all(_is_int(n) and n >= 0 for n in counts), f"{where}greedy counts are {counts}")
    _need(
        greedy["within_3x"] <= greedy["reached"] <= greedy["states"],
        f"{where}greedy counts {counts} are not within each other",
    )
    for key in ("mean_length", "mean_optimal", "mean_optimal_all"):
        value = greedy[key]
        _need(
            _is_number(value) and (math.isnan(value) or 0 <= value < math.inf),
            f"{where}greedy {key} is {value!r}",
        )


def _check_held_out(held: object, where: str) -> None:
    """Held-out greedy episodes: a count ≥ 1, the reached ones among them, a length ≥ 0."""
    _need(isinstance(held, dict), f"{where}held_out is not an object")
    assert isinstance(held, dict)
    _need(
        sorted(held) == ["episodes", "mean_length", "reached"],
        f"{where}held_out has {sorted(held)}",
    )
    episodes, reached, length = held["episodes"], held["reached"], held["mean_length"]
    _need(_is_int(episodes) and episodes >= 1, f"{where}held_out episodes is {episodes!r}")
    _need(_is_int(reached) and 0 <= reached <= episodes, f"{where}held_out reached is {reached!r}")
    _need(
        length is None or (_is_number(length) and 0 <= length < math.inf),
        f"{where}held_out mean_length is {length!r}",
    )


def _check_phase(data: object, shape: PhaseShape, where: str) -> None:
    """One phase against the phase it must be: goal, flag, one step count per trial within
    the cap, a cap flag per trial, and its evaluations' shapes."""
    _need(isinstance(data, dict), f"{where}is not an object")
    assert isinstance(data, dict)
    known = {"goal", "record", "steps", "capped", "greedy", "held_out"}
    _need(set(data) <= known and set(data) >= known - {"held_out"}, f"{where}has {sorted(data)}")
    _need(data["goal"] == shape.goal, f"{where}goal is {data['goal']!r}, not {shape.goal!r}")
    _need(data["record"] is shape.record, f"{where}record is {data['record']!r}")
    steps, capped = data["steps"], data["capped"]
    _need(isinstance(steps, list), f"{where}steps is not a list")
    _need(
        len(steps) == shape.trials, f"{where}has {len(steps):,} trials' steps, not {shape.trials:,}"
    )
    _need(
        all(_is_int(n) and 0 <= n <= shape.step_cap for n in steps),
        f"{where}steps are not whole numbers from 0 to the step cap {shape.step_cap:,}",
    )
    _need(
        isinstance(capped, list) and len(capped) == len(steps),
        f"{where}capped is not a list of one flag per trial",
    )
    _need(all(c in (0, 1) and _is_int(c) for c in capped), f"{where}capped flags are not 0 or 1")
    if data["greedy"] is not None:
        _check_greedy(data["greedy"], where)
    if data.get("held_out") is not None:
        _check_held_out(data["held_out"], where)


def checked_run(data: object, config: str, run: int, shapes: Sequence[PhaseShape]) -> RunRecord:
    """The record a run file holds, once all of it is checked against what run ``run`` of
    ``config`` writes (its fields and their types, one phase per phase of the configuration,
    one step count per trial, values within their ranges); else a :class:`RecordError`
    saying the first thing wrong.  Nothing of an unchecked file reaches a report."""
    _need(isinstance(data, dict), "it is not a JSON object")
    assert isinstance(data, dict)
    known = {"config", "run", "seconds", "phases", "fingerprint"}
    _need(set(data) <= known and set(data) >= known - {"fingerprint"}, f"it has {sorted(data)}")
    _need(data["config"] == config, f"its config is {data['config']!r}, not {config!r}")
    _need(_is_int(data["run"]) and data["run"] == run, f"its run is {data['run']!r}, not {run}")
    seconds = data["seconds"]
    _need(_is_number(seconds) and 0 <= seconds < math.inf, f"its seconds are {seconds!r}")
    _need(isinstance(data.get("fingerprint", ""), str), "its fingerprint is not text")
    phases = data["phases"]
    _need(
        isinstance(phases, list) and len(phases) == len(shapes),
        f"it has {len(phases) if isinstance(phases, list) else 'no'} phases, not {len(shapes)}",
    )
    for i, (phase, shape) in enumerate(zip(phases, shapes, strict=True)):
        _check_phase(phase, shape, f"phase {i}: ")
    return RunRecord.from_json(data)
