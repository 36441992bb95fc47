"""What a finished run leaves: its phases' trials and evaluations (``runs/<config>/run-NNN.json``).

:class:`RunRecord` is what a job returns and what an experiment folder keeps per
(configuration, run); its JSON form is read back on ``--resume``, also as earlier
versions wrote it.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import asdict, dataclass
from typing import Any

from rltops.exec.continuous import GreedySuccess
from rltops.studies.metrics import GreedySummary

__all__ = ["PhaseRecord", "RunRecord"]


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
