"""The hexapod environment: the :class:`~rltops.envs.Env` protocol over the PyBullet robot.

``environment hexapod(...)`` in a ``.tops`` file builds a :class:`HexapodEnv`
through :func:`from_binding` (with ``continuous = true``, a :class:`ContinuousHexapodEnv`:
the same robot, whose state is real features instead of bins; both are a
:class:`HexapodWorld`).  The observation is a :class:`HexapodObs`: the
discrete state index a tabular Q-module uses, and beside it the continuous
pose and features.  One primitive action is one gait cycle (``gait`` action
set: 0.5 s of simulated time) or one tripod move (``legs``: 0.2 s, one of four toggles).

Resets restore a snapshot of the robot standing at the origin heading +x, and
draw the beacons around it from the generator (``reset(seed)``), so a seeded
episode is bit-identical however many resets came before.  A robot that is not
upright is put back on its feet where it lies by the next action (a righting
reflex), so a fall costs a −1 for the running TOP and a step, not the trial.
"""

from __future__ import annotations

import hashlib
import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, replace
from functools import cached_property

import numpy as np

from rltops.envs.base import Seed, condition_holds
from rltops.envs.binding import binding_error
from rltops.envs.features import TILING_KEYS, Feature, RealFeature
from rltops.envs.hexapod.gait import (
    GAIT_PRIMITIVES,
    LEG_MOVES,
    GaitParams,
    LegConfig,
    cycle_targets,
    leg_pose,
    move_targets,
    rest_pose,
)
from rltops.envs.hexapod.sim import Pose, Simulator
from rltops.envs.hexapod.spec import HexapodSpec
from rltops.envs.hexapod.task import BeaconTask, Bins
from rltops.errors import UsageError
from rltops.model import Atom, Domain, Environment, Literal

__all__ = [
    "BEACON_PREDICATES",
    "ContinuousHexapodEnv",
    "HexapodEnv",
    "HexapodObs",
    "HexapodWorld",
    "from_binding",
]

BEACON_PREDICATES = ("facing", "facing_away", "near", "at", "far")


@dataclass(frozen=True, slots=True)
class HexapodObs:
    """What the robot senses after a primitive: the discrete state and the continuous one."""

    index: int
    """The bins' state (0 fallen); a :class:`ContinuousHexapodEnv` reads only whether it is 0."""
    pose: Pose
    features: tuple[tuple[float, float], ...]
    """Per beacon ``(distance, bearing)``."""
    progress: float = 0.0
    """``legs`` mode: metres gained along the start heading since the reset or :meth:`rebase`."""
    legs: int = 0
    """``legs`` mode: the :class:`LegConfig` index."""


class HexapodWorld:
    """A six-legged robot on a plane, walking among named beacons (or just walking).

    The simulator, the primitives, resets and the labeller, shared by the two views of
    its state: :class:`HexapodEnv` (bins, a state index) and :class:`ContinuousHexapodEnv`
    (real features).  ``rltops run`` and the video recorder drive either alike.
    """

    def __init__(
        self,
        task: BeaconTask | None = None,
        spec: HexapodSpec | None = None,
        gait: GaitParams | None = None,
        *,
        back: bool = False,
        stop: bool = False,
        stride_noise: float = 0.05,
        continuous: bool = True,
        gui: bool = False,
        markers: bool = False,
        solver_iterations: int = 50,
        substeps: int = 4,
        rng: np.random.Generator | None = None,
    ) -> None:
        self.task = task or BeaconTask()
        self.spec = spec or HexapodSpec()
        self.gait = gait or GaitParams(control_dt=substeps / 240)
        if abs(self.gait.control_dt - substeps / 240) > 1e-12:
            self.gait = replace(self.gait, control_dt=substeps / 240)
        if not 0 <= stride_noise < 1:
            raise UsageError(f"stride_noise must be in [0, 1), not {stride_noise}")
        self.stride_noise = stride_noise
        self.continuous = continuous
        self._walked = False
        self.mode = self.task.mode
        if self.mode == "gait":
            names = ["forward", "turn_left", "turn_right"]
            if back:
                names.append("back")
            if stop:
                names.append("stop")
            self._actions: tuple[str, ...] = tuple(names)
            self._cycles: list[tuple[np.ndarray, np.ndarray]] = []
            for name in self._actions:
                full = cycle_targets(self.spec, self.gait, name)
                flat = cycle_targets(self.spec, self.gait, name, stride=0.0)
                self._cycles.append((flat, full - flat))
        else:
            self._actions = LEG_MOVES
        self.sim = Simulator(
            self.spec,
            gui=gui,
            substeps=substeps,
            solver_iterations=solver_iterations,
            markers=len(self.task.beacons) if (markers or gui) else 0,
        )
        self._start_legs = LegConfig()
        settle = round(0.5 * 240 / substeps)
        pose0 = rest_pose(self.spec) if self.mode == "gait" else self._pose_of(self._start_legs)
        self.sim.drive(np.tile(pose0, (settle, 1)))
        self._snapshot = self.sim.snapshot()
        self._rng = rng if rng is not None else np.random.default_rng()
        self._beacons: tuple[tuple[float, float], ...] = ()
        self._legs = self._start_legs
        self._origin = (0.0, 0.0, 0.0)
        self.primitives = 0
        self._obs = self._observe()

    def _pose_of(self, config: LegConfig) -> np.ndarray:
        return leg_pose(self.spec, self.gait, config)

    def _digest(self, *extra: object) -> str:
        """12 hex digits of a hash of robot, bins, beacons, gait, actions (and ``extra``)."""
        key = (self.spec, self.task.bins, self.task.beacons, self.gait, self._actions, *extra)
        return hashlib.sha256(repr(key).encode()).hexdigest()[:12]

    # -- what both protocols share ------------------------------------------------------

    @property
    def actions(self) -> tuple[str, ...]:
        """Names of the primitives of this mode (gait cycles or leg moves)."""
        return self._actions

    @property
    def predicates(self) -> frozenset[str]:
        """The dynamic predicates this mode reports atoms of."""
        if self.mode == "legs":
            return frozenset({"upright", "advanced"})
        return frozenset({"upright", *BEACON_PREDICATES})

    def reset(self, seed: Seed = None, *, avoid: Sequence[Literal] | None = None) -> HexapodObs:
        """Restore the standing robot; draw beacons (``gait``) until ``avoid`` does not hold."""
        if seed is not None:
            self._rng = (
                seed if isinstance(seed, np.random.Generator) else np.random.default_rng(seed)
            )
        if self.mode == "legs":
            if self.continuous and self._walked and self._obs.index != 0:
                obs = self.rebase()  # a new walk TOP starts where the last one stopped
            else:
                obs = self.reset_to(())
            self._walked = True
            if avoid and condition_holds(avoid, self.atoms(obs)):
                text = " and ".join(str(lit) for lit in avoid)
                raise UsageError(f"no start state: {text} holds where the robot starts")
            return obs
        for _ in range(1000):
            obs = self.reset_to(self.task.draw_beacons(self._rng))
            if not avoid or not condition_holds(avoid, self.atoms(obs)):
                return obs
        text = " and ".join(str(lit) for lit in avoid or ())
        raise UsageError(f"no start state: {text} held in 1000 beacon placements")

    def step(self, action: int) -> HexapodObs:
        """Run one primitive in the simulator (a fallen robot is righted instead)."""
        if not 0 <= action < len(self._actions):
            raise UsageError(f"action {action} is not in range(0, {len(self._actions)})")
        self.primitives += 1
        if self._obs.index == 0:
            self._right()
        elif self.mode == "gait":
            flat, swing = self._cycles[action]
            factor = 1.0
            if self.stride_noise:
                factor += self.stride_noise * float(np.clip(self._rng.standard_normal(), -3, 3))
            self.sim.drive(flat + swing * factor)
        else:
            new = self._legs.after(action)
            self.sim.drive(move_targets(self.spec, self.gait, self._legs, new))
            self._legs = new
        self._obs = self._observe()
        return self._obs

    def atoms(self, observation: HexapodObs) -> frozenset[Atom]:
        """The high-level state: the labeller on the raw observation (:meth:`label`)."""
        return self.label(observation)

    # -- beyond the protocol ------------------------------------------------------------

    @property
    def observation(self) -> HexapodObs:
        """The latest observation (after the last reset or step)."""
        return self._obs

    @property
    def beacons(self) -> tuple[tuple[float, float], ...]:
        """Beacon positions ``(x, y)`` of this episode, in the task's beacon order."""
        return self._beacons

    def draw_start(self, rng: np.random.Generator) -> tuple[tuple[float, float], ...]:
        """A beacon placement as :meth:`reset` would draw it (for fixed held-out starts)."""
        return self.task.draw_beacons(rng)

    def reset_to(self, beacons: Sequence[tuple[float, float]]) -> HexapodObs:
        r"""Restore the standing robot at the origin with the beacons at given positions.

        In the ``legs`` mode (``beacons == ()``) this is the fresh start; :meth:`reset`
        restores it only for the first trial (or after a fall) when ``continuous``
        (the default), and otherwise calls :meth:`rebase`, so successive trials chain
        into one long walk and the learner sees the whole gait cycle.
        """
        if len(beacons) != (0 if self.mode == "legs" else len(self.task.beacons)):
            raise UsageError(f"expected {len(self.task.beacons)} beacon positions")
        self.sim.restore(self._snapshot)
        self._beacons = tuple((float(x), float(y)) for x, y in beacons)
        for k, (x, y) in enumerate(self._beacons):
            self.sim.place_marker(k, x, y)
        self._legs = self._start_legs
        pose = self.sim.pose()
        self._origin = (pose.x, pose.y, pose.yaw)
        self._obs = self._observe()
        return self._obs

    def rebase(self) -> HexapodObs:
        """``legs`` mode: measure progress from here (a new ``walk`` TOP starting)."""
        pose = self.sim.pose()
        self._origin = (pose.x, pose.y, pose.yaw)
        self._obs = self._observe()
        return self._obs

    def label(self, observation: HexapodObs) -> frozenset[Atom]:
        """The labeller on the continuous observation (agrees with :meth:`atoms`)."""
        return self.task.label(
            observation.pose.up, observation.features, progress=observation.progress
        )

    def on_control(self, callback: Callable[[], None] | None) -> None:
        """Call ``callback`` after every control step (video frames, a real-time GUI)."""
        self.sim.on_control = callback

    @property
    def physics_steps(self) -> int:
        """Simulator steps taken so far (for speed measurements)."""
        return self.sim.physics_steps

    def close(self) -> None:
        """Release the simulator."""
        self.sim.close()

    def _right(self) -> None:
        pose = self.sim.pose()
        self.sim.place_robot(pose.x, pose.y, pose.yaw)
        self._legs = self._start_legs
        pose0 = rest_pose(self.spec) if self.mode == "gait" else self._pose_of(self._legs)
        self.sim.drive(np.tile(pose0, (round(0.25 / self.gait.control_dt), 1)))

    def _observe(self) -> HexapodObs:
        pose = self.sim.pose()
        upright = pose.up >= self.task.upright_min
        if self.mode == "legs":
            x0, y0, h0 = self._origin
            progress = (pose.x - x0) * math.cos(h0) + (pose.y - y0) * math.sin(h0)
            legs = self._legs.index
            index = self.task.index(upright, legs=legs, progress=progress)
            return HexapodObs(index, pose, (), progress, legs)
        features = self.task.features(pose.x, pose.y, pose.yaw, self._beacons)
        return HexapodObs(self.task.index(upright, features), pose, features)


class HexapodEnv(HexapodWorld):
    """The hexapod as a tabular world: the low-level state is the bins' state index."""

    @property
    def n_states(self) -> int:
        """The task's discrete states (its bins; index 0 is fallen)."""
        return self.task.n_states

    @property
    def features(self) -> tuple[Feature, ...]:
        """The state's bins by name (:attr:`BeaconTask.named_features`), what a TOP may see."""
        return self.task.named_features

    def feature_table(self) -> np.ndarray:
        """Every state's bins."""
        return self.task.feature_table()

    @cached_property
    def state_space_id(self) -> str:
        """A hash of robot, bins, beacons, gait and actions: saved Q-modules check it."""
        return f"hexapod/{self.mode}/{self._digest()}"

    @cached_property
    def _index_atoms(self) -> list[frozenset[Atom] | None]:
        return [None] * self.task.n_states

    def state_index(self, observation: HexapodObs) -> int:
        """The discrete state the observation carries."""
        return observation.index

    def atoms(self, observation: HexapodObs) -> frozenset[Atom]:
        """The high-level state of the observation's index, computed once per index."""
        s = observation.index
        cache = self._index_atoms
        atoms = cache[s]
        if atoms is None:
            atoms = cache[s] = self.task.index_atoms(s)
        return atoms

    def __repr__(self) -> str:
        return (
            f"HexapodEnv({self.mode}: {self.n_states} states x {len(self.actions)} actions "
            f"({', '.join(self.actions)}), beacons {list(self.task.beacons)})"
        )


class ContinuousHexapodEnv(HexapodWorld):
    """The hexapod without bins: a :class:`~rltops.envs.base.ContinuousEnv` (``gait`` only).

    The state is :attr:`real_features` (``upright``, then per beacon its distance and
    bearing; :meth:`BeaconTask.real_features`), read off the raw pose after every
    primitive.  The atoms are the labeller's on that raw observation, with the bins'
    edges as thresholds (so the same atoms as :class:`HexapodEnv` with the same
    ``sectors`` and ``distance_edges``):

    * ``upright``: the up axis' z ≥ 0.7;
    * ``facing(b)``: −w/2 ≤ bearing < w/2, w = 2π / ``sectors`` (±15° by default);
    * ``facing_away(b)``: the bearing at or beyond the edge of the first sector whose
      centre is more than 90° off (bearing ≥ 105° or < −105° by default);
    * ``at(b)``: distance < the first edge (0.3 m); ``near(b)``: < the second (0.7 m);
    * ``far(b)``: distance ≥ the last edge (2.2 m).

    Resets, primitives, seeds and starts are :class:`HexapodWorld`'s, as for the tabular
    view; there is no ``n_states`` nor ``state_index``.
    """

    def __init__(
        self,
        task: BeaconTask | None = None,
        spec: HexapodSpec | None = None,
        gait: GaitParams | None = None,
        *,
        back: bool = False,
        stop: bool = False,
        stride_noise: float = 0.05,
        gui: bool = False,
        markers: bool = False,
        solver_iterations: int = 50,
        substeps: int = 4,
        rng: np.random.Generator | None = None,
    ) -> None:
        if task is not None and task.mode != "gait":
            raise UsageError("continuous states are for the gait action set, not legs")
        super().__init__(
            task,
            spec,
            gait,
            back=back,
            stop=stop,
            stride_noise=stride_noise,
            gui=gui,
            markers=markers,
            solver_iterations=solver_iterations,
            substeps=substeps,
            rng=rng,
        )
        self._features = self.task.real_features()

    @property
    def real_features(self) -> tuple[RealFeature, ...]:
        """``upright``, then per beacon ``distance[_B]`` and ``bearing[_B]`` (with ranges)."""
        return self._features

    @cached_property
    def state_space_id(self) -> str:
        """``hexapod/continuous/gait/…``: a hash of robot, thresholds, beacons, gait, actions
        and the features' ranges and resolutions."""
        extra = (self._features, self.task.upright_min)
        return f"hexapod/continuous/{self.mode}/{self._digest(*extra)}"

    def feature_values(self, observation: HexapodObs) -> np.ndarray:
        """The observation's features (float64, :attr:`real_features`' order), from its pose."""
        return self.task.feature_vector(observation.pose.up, observation.features)

    def __repr__(self) -> str:
        feats = ", ".join(str(f) for f in self._features)
        return (
            f"ContinuousHexapodEnv({self.mode}: features {feats}; {len(self.actions)} actions "
            f"({', '.join(self.actions)}), beacons {list(self.task.beacons)})"
        )


def _beacon_names(domain: Domain) -> tuple[str, ...]:
    names: list[str] = []
    for pred in domain.predicates:
        if pred.name in BEACON_PREDICATES and pred.arity == 1 and not pred.static:
            try:
                constants = domain.type(pred.params[0].type).constants
            except UsageError:
                continue
            names += [c for c in constants if c not in names]
    return tuple(names)


_PARAMS = (
    "actions",
    "back",
    "stop",
    "sectors",
    "distance_edges",
    "stride_noise",
    "start_min",
    "start_max",
    "dof",
    "solver_iterations",
    "continuous",
)


def from_binding(
    binding: Environment, domain: Domain, *, gui: bool = False, markers: bool = False
) -> HexapodEnv | ContinuousHexapodEnv:
    """``environment hexapod(actions = "gait" | "legs", sectors = 12, ...)``.

    Beacons are the constants of the argument type of the domain's beacon
    predicates (``facing``, ``near``, ``at``, ...), in declaration order.

    ``continuous`` means two things, by action set: with ``gait``, ``continuous = true``
    (default false) builds a :class:`ContinuousHexapodEnv`, whose ``sectors`` and
    ``distance_edges`` are then the labeller's thresholds, not bins, and whose tile-coding
    keys (:data:`~rltops.envs.features.TILING_KEYS`) are left to the executor; with
    ``legs`` (default true) each trial goes on walking from where the last one stopped.
    """
    for key, _ in binding.params:
        if key not in _PARAMS and key not in TILING_KEYS:
            raise binding_error(
                binding, f"hexapod has no parameter {key!r} (parameters: {', '.join(_PARAMS)})"
            )

    def number(key: str, default: float) -> float:
        value = binding.get(key, default)
        if isinstance(value, bool) or not isinstance(value, int | float):
            raise binding_error(binding, f"hexapod {key} must be a number, not {value!r}")
        return float(value)

    def flag(key: str, default: bool = False) -> bool:
        value = binding.get(key, default)
        if not isinstance(value, bool):
            raise binding_error(binding, f"hexapod {key} must be true or false, not {value!r}")
        return value

    mode = binding.get("actions", "gait")
    real = mode == "gait" and flag("continuous", False)
    for key, _ in binding.params:
        if key in TILING_KEYS and not real:
            raise binding_error(
                binding,
                f"hexapod {key} chooses a tile coding, so it needs "
                'actions = "gait", continuous = true (this hexapod has bins)',
            )
    edges_text = binding.get("distance_edges", "0.3 0.7 1.1 1.6 2.2")
    if not isinstance(edges_text, str):
        raise binding_error(binding, 'hexapod distance_edges must be a string like "0.3 0.7"')
    try:
        edges = tuple(float(v) for v in edges_text.replace(",", " ").split())
        bins = Bins(sectors=int(number("sectors", 12)), distance_edges=edges)
        beacons = _beacon_names(domain) if mode == "gait" else ()
        task = BeaconTask(
            beacons=beacons,
            bins=bins,
            mode=str(mode),
            start_min=number("start_min", 1.0),
            start_max=number("start_max", 2.2),
        )
        if real:
            return ContinuousHexapodEnv(
                task,
                HexapodSpec(dof=int(number("dof", 3))),
                back=flag("back"),
                stop=flag("stop"),
                stride_noise=number("stride_noise", 0.05),
                solver_iterations=int(number("solver_iterations", 50)),
                gui=gui,
                markers=markers,
            )
        return HexapodEnv(
            task,
            HexapodSpec(dof=int(number("dof", 3))),
            back=flag("back"),
            stop=flag("stop"),
            stride_noise=number("stride_noise", 0.05),
            continuous=flag("continuous", True),
            solver_iterations=int(number("solver_iterations", 50)),
            gui=gui,
            markers=markers,
        )
    except ValueError as exc:
        raise binding_error(binding, f"hexapod: {exc}") from None
    except UsageError as exc:
        raise binding_error(binding, str(exc)) from None


assert set(GAIT_PRIMITIVES) >= {"forward", "turn_left", "turn_right", "back", "stop"}
