"""Bounded work and silent wrong answers (issue 30): each class with variations.

* count before making: groundings, sweep grids, tile codings and drawings are refused from
  their counted size before the work starts (and ``dot`` never outlives a command);
* NaN and ±inf observations are an error at the step that produced them, naming the feature;
* a lone ``\\r`` ends a line like ``\\r\\n`` (``check``, ``fmt``, error positions, PDDL);
* an unreachable goal is said at plan time, at ``check --env`` and after ``learn``;
* a TOP whose post-condition its pre-image already gives is a warning diagnostic.

CLI cases run as subprocesses under :mod:`robust_cli`'s limits (no process may outlive one);
library cases run in the test's process.  No case depends on the clock.
"""

from __future__ import annotations

import math
import os
import re
import shutil
import signal
import time
from pathlib import Path

import gymnasium
import numpy as np
import pytest
from gymnasium import spaces
from robust_cli import ROOT, kill_session, require_linux, run, session_members, start

import rltops
from rltops.envs.features import RealFeature
from rltops.errors import RltopsError, SourceError, UsageError
from rltops.exec import Engine, ExecutorConfig
from rltops.exec.continuous import MAX_TABLE_WEIGHTS, ContinuousExecutor
from rltops.gym.discretise import UniformDiscretiser
from rltops.gym.environment import ContinuousGymnasiumEnv, GymnasiumEnv
from rltops.learning.tiles import MAX_TILE_MEMORY, TileCoding
from rltops.planning import Status, build_tree
from rltops.strips.grounding import GroundingBudget, GroundingLimitError, ground_schemas
from rltops.studies.sweep import MAX_SWEEP_POINTS, parse_sweep
from tests.continuous.lineworld import LINE_TOPS, LineWorld

DOMAINS = ROOT / "domains"
DIAGNOSTIC = re.compile(r"^\S+:\d+:\d+: error: .+\n.*\n *\^~*$")


def write(path: Path, text: str | bytes) -> str:
    """Write ``text`` to ``path`` (bytes as they are) and give its path."""
    if isinstance(text, bytes):
        path.write_bytes(text)
    else:
        path.write_text(text, encoding="utf-8")
    return str(path)


# -- count before making: groundings ------------------------------------------------------


def domain_of(params: int, constants: int, where: str = "", extra: str = "") -> str:
    """A TOP of ``params`` parameters over a type of ``constants`` constants."""
    names = "abcdefgh"[:params]
    consts = ", ".join(f"c{i}" for i in range(constants))
    typed = ", ".join(f"{v}: T" for v in names)
    return (
        f"domain big\ntype T = {{{consts}}}\npredicate p({typed})\n{extra}"
        f"top t({typed}) {where} pre true post p({', '.join(names)})\n"
        f"goal g = p({', '.join('c0' for _ in names)})\n"
    )


@pytest.mark.parametrize(
    ("source", "least"),
    [
        (domain_of(4, 200), "1,600,000,000 ground TOPs (200 × 200 × 200 × 200"),
        (domain_of(3, 500, "where a != b"), "124,750,000 ground TOPs (500 × 499 × 500"),
        (domain_of(2, 2000, "where a != b and b != c0"), "3,996,000 ground TOPs (2,000 × 1,998"),
        (
            domain_of(3, 300, "where not q(c)", "predicate q(x: T) static\nfact q(c0), q(c1)\n"),
            "26,820,000 ground TOPs (300 × 300 × 298",
        ),
    ],
    ids=["no-where", "not-equal", "not-equal-constant", "negative-static"],
)
def test_a_grounding_that_cannot_fit_is_refused_before_any_top_is_made(
    source: str, least: str
) -> None:
    with pytest.raises(SourceError) as info:
        rltops.loads(source, name="big.tops")
    text = str(info.value)
    assert f"its parameters give at least {least}, counted before making any)" in text
    assert "(0 made so far)" in text
    assert DIAGNOSTIC.match(text), text


def test_the_count_is_a_lower_bound_a_where_it_cannot_count_is_left_to_the_budget() -> None:
    """A sparse `where` (values from the facts) over a large type grounds as before."""
    rooms = 300
    doors = ", ".join(
        f"door(r{i}, r{(i + 1) % rooms}), door(r{(i + 1) % rooms}, r{i})" for i in range(rooms)
    )
    source = (
        f"domain ring\ntype R = {{{', '.join(f'r{i}' for i in range(rooms))}}}\n"
        "predicate at(x: R) exclusive\npredicate door(a: R, b: R) static\n"
        f"predicate seen(a: R, b: R, c: R)\nfact {doors}\n"
        "top walk(a: R, b: R, c: R) where door(a, b) and door(b, c) pre at(a) post seen(a, b, c)\n"
        "goal g = seen(r0, r1, r2)\n"
    )
    domain = rltops.loads(source, max_ground_tops=5_000)  # 27,000,000 bindings in the product
    assert len(domain.tops) == rooms * 2 * 2


def test_the_count_spends_what_earlier_schemas_left() -> None:
    domain = rltops.loads(domain_of(2, 30))  # 900 TOPs
    schema = domain.schemas[0]
    types = {t.name: t for t in domain.types}
    budget = GroundingBudget.start(1_000)
    budget.tops = 200  # an earlier schema made 200: 900 more cannot fit
    with pytest.raises(GroundingLimitError) as info:
        ground_schemas([schema], types, (), frozenset(), frozenset(), budget)
    assert info.value.made == 200 and "at least 900 ground TOPs" in info.value.why
    assert budget.tries == 0  # not one binding tried


def test_an_exclusive_pre_image_is_counted_as_bindings_not_tops() -> None:
    """Groundings an exclusive predicate may drop are bounded by the bindings rule instead."""
    source = (
        domain_of(2, 8000)
        .replace("predicate p(", "predicate at(x: T) exclusive\npredicate p(")
        .replace("pre true", "pre at(a) and at(b)")
    )
    with pytest.raises(SourceError, match=r"at least 64,000,000 bindings to try"):
        rltops.loads(source, name="big.tops")


def test_check_refuses_at_once_from_the_command_line(tmp_path: Path) -> None:
    require_linux()
    path = write(tmp_path / "big.tops", domain_of(3, 20))
    got = run(["check", path, "--max-ground-tops", "1000"], tmp_path)
    assert got.code == 1 and not got.out
    assert "at least 8,000 ground TOPs (20 × 20 × 20, counted before making any)" in got.err
    assert "Traceback" not in got.err


# -- count before making: sweep grids -------------------------------------------------------


def sweep_text(grid: str, points: str = "") -> str:
    return (
        f'name = "huge"\nexperiment = "{DOMAINS.parent / "experiments" / "paper.toml"}"\n'
        f"runs = 1\ntrials = 1\n[grid]\n{grid}\n{points}"
    )


def values(n: int, scale: float = 1e-4) -> str:
    """A TOML array of ``n`` distinct small numbers."""
    return "[" + ", ".join(f"{scale * (i + 1):.6g}" for i in range(n)) + "]"


def seeds(n: int) -> str:
    """A TOML array of the seeds 0 … n − 1."""
    return "[" + ", ".join(str(i) for i in range(n)) + "]"


HUGE_GRID = f"epsilon = {values(1000)}\nseed = {seeds(1000)}\n'params.gamma' = {values(100, 0.001)}"


@pytest.mark.parametrize(
    ("grid", "points", "count"),
    [
        (HUGE_GRID, "", "100,000,000"),
        (f"epsilon = {values(100)}\nseed = {seeds(101)}", "", "10,100"),
        (
            f"epsilon = {values(100)}\nseed = {seeds(100)}",
            "[[points]]\nepsilon = 0.5\n[[points]]\nepsilon = 0.25\n",
            "10,002",
        ),
    ],
    ids=["10^8-grid", "just-over", "grid-and-points"],
)
def test_a_sweep_grid_is_counted_before_its_points_are_made(
    grid: str, points: str, count: str
) -> None:
    with pytest.raises(UsageError) as info:
        parse_sweep(sweep_text(grid, points), "huge.toml")
    assert f"the sweep has {count} points" in str(info.value)
    assert f"more than the {MAX_SWEEP_POINTS:,} a sweep may have" in str(info.value)


def test_the_sweep_command_refuses_a_huge_grid_and_writes_nothing(tmp_path: Path) -> None:
    require_linux()
    path = write(tmp_path / "huge.toml", sweep_text(HUGE_GRID))
    got = run(["sweep", path, "--out", str(tmp_path / "out")], tmp_path)
    assert got.code == 1
    assert "the sweep has 100,000,000 points (grid 1,000 × 1,000 × 100" in got.err
    assert not (tmp_path / "out").exists()


# -- count before making: tile codings ------------------------------------------------------

MOUNTAIN_CAR = (DOMAINS / "mountain_car.tops").read_text(encoding="utf-8")


def car(line: str) -> str:
    """The Mountain Car domain with another environment line."""
    return re.sub(r"^environment mountain_car\(.*\)$", line, MOUNTAIN_CAR, flags=re.M)


@pytest.mark.parametrize(
    ("line", "said"),
    [
        ("environment mountain_car(resolution = 100000000)", "reach 80,000,001,600,000,008 tiles"),
        (
            "environment mountain_car(resolution = 9223372036854775807)",
            "resolution 9,223,372,036,854,775,807 is more than the 1,073,741,824 tiles",
        ),
        ("environment mountain_car(memory = 1073741824)", "memory 1,073,741,824 is more than"),
        ("environment mountain_car(tilings = 1000000000)", "1,000,000,000 tilings of"),
        (
            "environment mountain_car(resolution = 500, memory = 16777216)",
            f"more than the {MAX_TABLE_WEIGHTS:,} a continuous executor allocates",
        ),
    ],
    ids=["resolution-1e8", "resolution-2^63-1", "memory", "tilings", "whole-table"],
)
def test_check_env_and_learn_refuse_a_tile_table_too_large(
    tmp_path: Path, line: str, said: str
) -> None:
    require_linux()
    (tmp_path / "car.tops").write_text(car(line), encoding="utf-8")
    for args in (["check", "--env", "car.tops"], ["learn", "car.tops", "--trials", "1"]):
        got = run(args, tmp_path)
        assert got.code == 1, (args, got.err)
        assert said in got.err and "Traceback" not in got.err
        assert got.err.startswith("car.tops:") and ": error: " in got.err  # at the line


def test_a_tops_own_tiles_clause_is_where_its_table_is_refused() -> None:
    source = MOUNTAIN_CAR.replace(
        "post swinging\n", 'post swinging tiles(resolution = "100000, 100000")\n', 1
    )
    domain = rltops.loads(source, name="car.tops")
    from rltops.envs import make_environment

    with pytest.raises(SourceError) as info:
        ContinuousExecutor(domain, domain.goals[0].name, make_environment(domain), ExecutorConfig())
    assert "TOP rock: tile coding:" in str(info.value)
    line = source.splitlines()[info.value.first.span.line - 1]
    assert line[info.value.first.span.column - 1 :].startswith("tiles(")  # at the TOP's clause


def test_the_tile_coding_bounds_hold_in_the_library() -> None:
    with pytest.raises(UsageError, match="weights per action"):
        TileCoding(("x",), (0.0,), (1.0,), (10**7,))
    ok = TileCoding(("x",), (0.0,), (1.0,), (10**7,), memory=MAX_TILE_MEMORY)  # hashed
    assert ok.memory == MAX_TILE_MEMORY


# -- count before making: drawing -----------------------------------------------------------


def chain(n: int) -> str:
    """A domain whose universal tree has ``n`` nodes (a ternary tree of rooms)."""
    rooms = ", ".join(str(i) for i in range(n))
    doors = ", ".join(f"door({i}, {(i - 1) // 3})" for i in range(1, n))
    return (
        f"domain chain\ntype Room = {{{rooms}}}\npredicate room(r: Room) exclusive\n"
        f"predicate door(a: Room, b: Room) static\nfact {doors}\n"
        "top go(a: Room, b: Room)\n    where door(a, b)\n    pre room(a)\n    post room(b)\n"
        "goal home = room(0)\n"
    )


def need_dot() -> None:
    require_linux()
    if shutil.which("dot") is None:
        pytest.skip("Graphviz's dot is not installed")


@pytest.mark.parametrize("suffix", ["svg", "png", "pdf"])
def test_a_tree_too_large_to_draw_is_refused_before_dot_starts(tmp_path: Path, suffix: str) -> None:
    require_linux()
    path = write(tmp_path / "chain.tops", chain(2500))
    got = run(["plan", path, "--render", f"t.{suffix}"], tmp_path)
    assert got.code == 1
    assert "the tree has 2,500 nodes, more than the 2,000 Graphviz is given" in got.err
    assert not (tmp_path / f"t.{suffix}").exists()
    fine = run(["plan", path, "--render", "t.dot"], tmp_path)  # text has no limit
    assert fine.code == 0 and (tmp_path / "t.dot").is_file()


def test_plans_timeout_covers_dot_and_ends_it(tmp_path: Path) -> None:
    need_dot()
    path = write(tmp_path / "chain.tops", chain(4000))
    got = run(
        ["plan", path, "--render", "t.svg", "--render-max-nodes", "5000", "--timeout", "0.5"],
        tmp_path,
    )  # run() fails the test if dot (in the command's session) outlives it
    assert got.code == 1
    assert "Graphviz 'dot' was stopped after the --timeout of 0.5 s drawing SVG" in got.err
    assert not (tmp_path / "t.svg").exists()


def dot_started(sid: int, patience: float = 300.0) -> bool:
    """Whether a `dot` process appears in session ``sid`` within ``patience`` s."""
    deadline = time.monotonic() + patience
    while time.monotonic() < deadline:
        for pid in session_members(sid):
            try:
                name = Path(f"/proc/{pid}/comm").read_text().strip()
            except OSError:
                continue
            if name == "dot":
                return True
        time.sleep(0.05)
    return False


@pytest.mark.parametrize("sig", [signal.SIGTERM, signal.SIGINT], ids=["SIGTERM", "Ctrl-C"])
def test_a_signal_while_dot_draws_ends_dot_too(tmp_path: Path, sig: signal.Signals) -> None:
    need_dot()
    path = write(tmp_path / "chain.tops", chain(4000))
    proc = start(["plan", path, "--render", "t.svg", "--render-max-nodes", "5000"], tmp_path)
    try:
        assert dot_started(proc.pid), "dot never started"
        os.kill(proc.pid, sig)  # rltops only, not its group: dot is ended by rltops
        _out, err = proc.communicate(timeout=600)  # a hang's cap, not a clock
        assert proc.returncode == 130, err
        deadline = time.monotonic() + 300  # a hang's cap: dot ends within seconds
        while session_members(proc.pid) and time.monotonic() < deadline:
            time.sleep(0.05)
        assert not session_members(proc.pid), "dot outlived rltops"
        assert not (tmp_path / "t.svg").exists()
    finally:
        kill_session(proc)


def test_render_bytes_timeout_in_the_library_leaves_no_dot() -> None:
    need_dot()
    from rltops.render import render_bytes, to_dot

    tree = build_tree(rltops.loads(chain(4000)), "home")
    before = set(_children())
    with pytest.raises(RltopsError, match=r"stopped after the --timeout of 0\.2 s"):
        render_bytes(to_dot(tree), "svg", timeout=0.2)
    assert set(_children()) <= before


def _children() -> list[int]:
    """This process's live children."""
    me = str(os.getpid())
    found = []
    for entry in Path("/proc").iterdir():
        if entry.name.isdigit():
            try:
                stat = (entry / "stat").read_text()
            except OSError:
                continue
            fields = stat[stat.rindex(")") + 2 :].split()
            if fields[1] == me and fields[0] != "Z":
                found.append(int(entry.name))
    return found


# -- NaN and ±inf observations --------------------------------------------------------------


class Broken(gymnasium.Env):  # type: ignore[type-arg]
    """A two-dimensional Box world whose observation turns bad at step ``at`` (0: at reset)."""

    def __init__(self, at: int, value: float, dim: int) -> None:
        self.observation_space = spaces.Box(np.zeros(2), np.ones(2), dtype=np.float64)
        self.action_space = spaces.Discrete(2)
        self.at, self.value, self.dim = at, value, dim
        self.t = 0

    def _obs(self) -> np.ndarray:
        x = np.array([0.5, 0.5])
        if self.t >= self.at:
            x[self.dim] = self.value
        return x

    def reset(
        self, *, seed: int | None = None, options: object = None
    ) -> tuple[np.ndarray, dict[str, object]]:
        self.t = 0
        return self._obs(), {}

    def step(self, action: int) -> tuple[np.ndarray, float, bool, bool, dict[str, object]]:
        self.t += 1
        return self._obs(), 0.0, False, False, {}


def no_atoms(_observation: object) -> list[str]:
    return []


BAD = [math.nan, math.inf, -math.inf]


@pytest.mark.parametrize("value", BAD, ids=["nan", "inf", "-inf"])
@pytest.mark.parametrize(("at", "dim", "name"), [(3, 1, "velocity"), (0, 0, "position")])
def test_a_continuous_world_names_the_feature_and_the_step(
    value: float, at: int, dim: int, name: str
) -> None:
    feats = [RealFeature("position", 0.0, 1.0), RealFeature("velocity", 0.0, 1.0)]
    env = ContinuousGymnasiumEnv(Broken(at, value, dim), no_atoms, features=feats, predicates=["p"])
    with pytest.raises(RltopsError) as info:
        env.reset(0)
        for _ in range(5):
            env.step(0)
    when = f"step {at}" if at else "reset"
    assert f"the observation at {when} of the episode has {name} = {value}" in str(info.value)


@pytest.mark.parametrize("value", BAD, ids=["nan", "inf", "-inf"])
def test_a_bins_world_refuses_a_bad_value_instead_of_a_silent_cell(value: float) -> None:
    grid = UniformDiscretiser([0.0, 0.0], [1.0, 1.0], [4, 4])
    env = GymnasiumEnv(Broken(2, value, 0), no_atoms, predicates=["p"], discretiser=grid)
    env.reset(0)
    env.step(0)
    with pytest.raises(RltopsError, match=rf"at step 2 of the episode has dimension 0 = {value}"):
        env.step(0)
    with pytest.raises(UsageError, match="observation dimension 1 is"):
        grid.cell([0.5, value])  # the grid itself, called directly


class BrokenLine(LineWorld):
    """The line world whose feature turns NaN after a few steps (a user's ContinuousEnv)."""

    def __init__(self, value: float) -> None:
        super().__init__()
        self.value, self.t = value, 0

    def reset(self, seed: object = None, *, avoid: object = None) -> np.ndarray:
        self.t = 0
        return super().reset(seed, avoid=avoid)  # type: ignore[arg-type]

    def step(self, action: int) -> np.ndarray:
        self.t += 1
        obs = super().step(action)
        return np.array([self.value]) if self.t >= 4 else obs


@pytest.mark.parametrize("value", BAD, ids=["nan", "inf", "-inf"])
def test_any_continuous_world_fails_at_the_step_naming_the_feature(value: float) -> None:
    domain = rltops.loads(LINE_TOPS)
    config = ExecutorConfig(engine=Engine.PYTHON, epsilon=0.2)
    ex = ContinuousExecutor(domain, "end", BrokenLine(value), config, rng=5)  # type: ignore[arg-type]
    with pytest.raises(RltopsError, match=rf"at step 4 of the episode has x = {value}"):
        ex.trial_batch(1)


# -- CR-only line endings -------------------------------------------------------------------

TWO_TOPS = [
    "domain cr",
    "# the first TOP is here; a comment must end at its line",
    "predicate p",
    "predicate q  # and this one too",
    "top a pre true post p",
    "top b pre p post q",
    "goal g = q",
    "",
]


@pytest.mark.parametrize("end", ["\r", "\r\n", "mixed"], ids=["CR", "CRLF", "mixed"])
def test_check_sees_every_top_of_a_cr_file(tmp_path: Path, end: str) -> None:
    require_linux()
    if end == "mixed":
        text = "".join(line + ("\r", "\r\n", "\n")[i % 3] for i, line in enumerate(TWO_TOPS[:-1]))
    else:
        text = end.join(TWO_TOPS)
    path = write(tmp_path / "cr.tops", text.encode())
    got = run(["check", path], tmp_path)
    assert got.code == 0, got.err
    assert "2 predicates, 2 ground TOPs, 1 goal" in got.out


def test_errors_in_a_cr_file_point_at_the_right_line_and_column(tmp_path: Path) -> None:
    require_linux()
    lines = [*TWO_TOPS[:5], "top b pre p post qq", *TWO_TOPS[6:]]
    path = write(tmp_path / "cr.tops", "\r".join(lines).encode())
    got = run(["check", path], tmp_path)
    assert got.code == 1
    assert got.err.startswith(f"{path}:6:18: error: unknown predicate 'qq'")
    shown = got.err.splitlines()
    assert shown[1] == "top b pre p post qq" and shown[2] == " " * 17 + "^~"
    with pytest.raises(SourceError) as info:  # the library, on text with lone CRs
        rltops.loads("\r".join(lines), name="cr.tops")
    span = info.value.first.span
    assert (span.line, span.column) == (6, 18)


def test_fmt_rewrites_a_cr_file_with_its_comments_in_place(tmp_path: Path) -> None:
    require_linux()
    path = tmp_path / "cr.tops"
    path.write_bytes("\r".join(TWO_TOPS).encode())
    checked = run(["fmt", "--check", str(path)], tmp_path)
    assert checked.code == 1 and "not formatted" in checked.err
    assert run(["fmt", str(path)], tmp_path).code == 0
    text = path.read_bytes().decode()
    assert "\r" not in text
    assert "# the first TOP is here; a comment must end at its line\n" in text
    assert "top a" in text and "top b" in text
    assert run(["fmt", "--check", str(path)], tmp_path).code == 0
    assert len(rltops.load(path).tops) == 2


def test_a_cr_pddl_task_keeps_everything_after_a_comment(tmp_path: Path) -> None:
    require_linux()
    domain = [
        "(define (domain d) ; a comment",
        "  (:predicates (p) (q))",
        "  (:action a :parameters () :precondition () :effect (p))",
        "  (:action b :parameters () :precondition (p) :effect (q)))",
    ]
    problem = ["(define (problem t) (:domain d) ; another", "  (:init) (:goal (q)))"]
    d = write(tmp_path / "d.pddl", "\r".join(domain).encode())
    p = write(tmp_path / "p.pddl", "\r".join(problem).encode())
    got = run(["plan", d, p], tmp_path)
    assert got.code == 0, got.err
    assert got.out.splitlines()[:2] == ["(a)", "(b)"]


# -- unreachable goals ----------------------------------------------------------------------

OFFICE = """\
domain office
predicate signed
predicate drafted
predicate locked
top draft pre true post drafted
top lock pre true post locked
goal sign = drafted and signed
goal two = signed and not locked and drafted
goal only = signed
"""


@pytest.mark.parametrize(
    ("goal", "missing"),
    [("sign", "signed"), ("two", "not locked, signed"), ("only", "signed")],
)
def test_plan_says_a_goal_no_top_achieves_is_unreachable(
    tmp_path: Path, goal: str, missing: str
) -> None:
    require_linux()
    path = write(tmp_path / "office.tops", OFFICE)
    got = run(["plan", path, "--goal", goal], tmp_path)
    assert got.code == 1 and not got.out
    assert f"is unreachable: no TOP achieves {missing}" in got.err
    tree = build_tree(rltops.loads(OFFICE), goal)
    assert tree.result.status is Status.UNREACHABLE and not tree.result.ok


def test_a_goal_reachable_from_a_given_state_still_plans(tmp_path: Path) -> None:
    require_linux()
    path = write(tmp_path / "office.tops", OFFICE)
    got = run(["plan", path, "--goal", "sign", "--from", "signed"], tmp_path)
    assert got.code == 0 and got.out == "draft\n"


def layout(tmp_path: Path, *doors: tuple[int, int]) -> str:
    """The five-room domain on its layout with the given door cells walled up."""
    rows = [list(r) for r in (ROOT / "rltops/envs/layouts/five_rooms.txt").read_text().split("\n")]
    for y, x in doors:
        rows[y][x] = "#"
    (tmp_path / "walled.txt").write_text("\n".join("".join(r) for r in rows), encoding="utf-8")
    text = (DOMAINS / "five_rooms.tops").read_text(encoding="utf-8")
    return write(
        tmp_path / "walled.tops", text.replace('layout = "five_rooms"', 'layout = "walled.txt"')
    )


def test_check_env_says_a_sealed_goal_room_is_unreachable(tmp_path: Path) -> None:
    require_linux()
    path = layout(tmp_path, (13, 22))  # room 4's door
    got = run(["check", "--env", path], tmp_path)
    assert got.code == 1
    assert "goal room4 (room(4)) is unreachable: none of the 383 start states" in got.err
    assert DIAGNOSTIC.match(got.err.strip()), got.err


def test_check_env_warns_when_some_starts_cannot_reach_the_goal(tmp_path: Path) -> None:
    require_linux()
    path = layout(tmp_path, (7, 22))  # room 1 sealed: its cells cannot reach room 4
    got = run(["check", "--env", path], tmp_path)
    assert got.code == 0, got.err
    assert re.search(r"warning: goal room4 \(room\(4\)\): \d+ of the \d+ start states", got.err)


def test_learn_warns_when_every_trial_hit_the_step_cap(tmp_path: Path) -> None:
    require_linux()
    path = layout(tmp_path, (13, 22))
    args = ["learn", path, "--goal", "room4", "--trials", "2", "--runs", "2", "--jobs", "1"]
    got = run([*args, "--step-cap", "200", "--engine", "python", "--no-eval"], tmp_path)
    assert got.code == 0, got.err
    assert "rltops: warning: every trial of every run hit the step cap of 200" in got.err
    assert f"rltops check --env {path}" in got.err
    sound = [str(DOMAINS / "five_rooms.tops"), *args[2:], "--engine", "python", "--no-eval"]
    fine = run(["learn", *sound], tmp_path)
    assert fine.code == 0 and "warning" not in fine.err


# -- a TOP that achieves nothing ------------------------------------------------------------

IDLE = """\
domain idle
type Room = {0, 1, 2}
predicate room(r: Room) exclusive
predicate lit
predicate on
top stay pre lit and on post lit
top go(a: Room, b: Room)
    pre room(a)
    post room(b)
top move(a: Room, b: Room)
    where a != b
    pre room(a)
    post room(b)
top switch pre lit post on
goal g = room(2)
"""


def test_check_warns_at_a_top_whose_post_condition_already_holds(tmp_path: Path) -> None:
    require_linux()
    path = write(tmp_path / "idle.tops", IDLE)
    got = run(["check", path], tmp_path)
    assert got.code == 0 and "ok — domain idle" in got.out
    warnings = re.findall(r"^\S+:(\d+):(\d+): warning: (.*)$", got.err, flags=re.M)
    assert [(int(line), int(col)) for line, col, _ in warnings] == [(6, 30), (7, 5)]
    assert "the post-condition of TOP 'stay' already holds in its pre-image" in warnings[0][2]
    assert "TOP 'go' at go(0,0): its post-condition room(0) already holds" in warnings[1][2]
    assert got.err.splitlines()[1] == "top stay pre lit and on post lit"  # quoted, with a caret
    assert got.err.splitlines()[2] == " " * 29 + "^~~"


def test_plan_shows_the_warning_and_a_sound_domain_has_none(tmp_path: Path) -> None:
    require_linux()
    path = write(tmp_path / "idle.tops", IDLE)
    got = run(["plan", path], tmp_path)
    assert got.code == 0 and got.err.count(": warning: ") == 2
    for name in ("five_rooms", "five_rooms_param", "blocks", "taxi"):
        assert rltops.load(DOMAINS / f"{name}.tops").warnings == ()
