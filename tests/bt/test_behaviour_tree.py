"""TR-trees as py_trees behaviour trees: the shape, and ticked in the world they act as rltops does."""

from __future__ import annotations

import sys
from pathlib import Path
from typing import Any

import numpy as np
import pytest

import rltops
from rltops.cli import main
from rltops.envs import make_environment
from rltops.errors import UsageError
from rltops.exec import ExecutorConfig
from rltops.exec.factory import make_executor
from rltops.learning import QLibrary
from rltops.planning import build_tree

py_trees = pytest.importorskip("py_trees", reason="the bt extra: pip install 'rltops[bt]'")

from rltops.bt import behaviour_tree, require_py_trees  # noqa: E402

ROOT = Path(__file__).resolve().parents[2]


@pytest.fixture(scope="module")
def rooms() -> tuple[Any, QLibrary]:
    """The five rooms and a library learnt with a small seeded budget."""
    domain = rltops.load(ROOT / "domains" / "five_rooms.tops")
    result = rltops.learn(domain, "room4", trials=60, runs=1, seed=0)
    library = result.runs[0].library
    assert library is not None
    return domain, library


def _executor_actions(
    domain: Any, goal: str, library: QLibrary, start_seed: int, cap: int
) -> tuple[Any, list[int]]:
    """rltops's own greedy episode from the start ``rltops run --seed`` draws, and the
    actions it sent to the world."""
    env = make_environment(domain)
    sent: list[int] = []
    step = env.step

    def recording(action: int) -> Any:
        sent.append(action)
        return step(action)

    env.step = recording  # type: ignore[method-assign]
    executor = make_executor(domain, goal, env, ExecutorConfig(epsilon=0.0), library=library, rng=0)
    start = env.reset(np.random.default_rng(start_seed), avoid=executor.goal.condition)
    return executor.greedy_episode(start, max_steps=cap), sent


def _start(domain: Any, goal: str, env: Any, seed: int) -> Any:
    return env.reset(np.random.default_rng(seed), avoid=domain.goal(goal).condition)


def test_the_shape_is_a_selector_of_condition_action_sequences(rooms: tuple[Any, QLibrary]) -> None:
    domain, _ = rooms
    tree = build_tree(domain, "room4")
    root = behaviour_tree(tree).root
    assert isinstance(root, py_trees.composites.Selector) and root.memory is False
    goal, *sequences = root.children
    assert goal.name == "goal room(4)"
    assert len(sequences) == len(tree) - 1
    for node, seq in zip(tree.activation_order()[1:], sequences, strict=True):
        assert isinstance(seq, py_trees.composites.Sequence) and seq.memory is False
        check, act = seq.children
        top = tree.top(node)
        assert top is not None
        assert (check.name, act.name) == (
            rltops.model.format_condition(tree.condition(node)),
            top.name,
        )


@pytest.mark.parametrize("seed", range(8))
def test_ticked_it_takes_the_executors_actions(rooms: tuple[Any, QLibrary], seed: int) -> None:
    domain, library = rooms
    env = make_environment(domain)
    bt = behaviour_tree(build_tree(domain, "room4"), env, library)
    run = bt.run(_start(domain, "room4", env, seed), max_steps=1000)
    path, sent = _executor_actions(domain, "room4", library, seed, 1000)
    assert run.reached and path.reached
    assert run.actions == sent
    assert run.states == list(path.states)
    assert run.tops == list(path.tops[: run.length])
    assert bt.root.status == py_trees.common.Status.SUCCESS


def test_a_state_no_node_covers_fails(rooms: tuple[Any, QLibrary]) -> None:
    domain, library = rooms
    env = make_environment(domain)
    shallow = build_tree(domain, "room4", max_depth=1)  # covers room 2 only
    start = env.reset(np.random.default_rng(0), avoid=domain.goal("room4").condition)
    while "room(2)" in {str(a) for a in env.atoms(start)}:
        start = env.reset()
    run = behaviour_tree(shallow, env, library).run(start)
    assert not run.reached and run.length == 0


def test_modules_that_see_part_of_the_state_are_read_through_their_view() -> None:
    text = (ROOT / "domains" / "five_rooms.tops").read_text(encoding="utf-8")
    text = text.replace("post room(4)", "post room(4)  sees x, y")
    text = text.replace("post room(2)\n", "post room(2)  sees y, x\n")  # go02, go12, go32, go42
    domain = rltops.loads(text, str(ROOT / "domains" / "seeing.tops"))
    assert sum(1 for t in domain.tops if t.sees) == 5
    library = rltops.learn(domain, "room4", trials=60, runs=1, seed=0).runs[0].library
    assert library is not None
    for seed in range(4):
        env = make_environment(domain)
        run = behaviour_tree(build_tree(domain, "room4"), env, library).run(
            _start(domain, "room4", env, seed), max_steps=500
        )
        path, sent = _executor_actions(domain, "room4", library, seed, 500)
        assert run.actions == sent and run.reached == path.reached


def test_running_needs_a_world_and_modules(rooms: tuple[Any, QLibrary]) -> None:
    with pytest.raises(UsageError, match="needs its world and learnt modules"):
        behaviour_tree(build_tree(rooms[0], "room4")).run()


def test_py_trees_own_renderings(rooms: tuple[Any, QLibrary]) -> None:
    bt = behaviour_tree(build_tree(rooms[0], "room4"))
    text = bt.ascii()
    assert text.splitlines()[0] == "[o] TR-tree room4"
    assert "[-] node 1 go24" in text and "--> room(2)" in text
    dot = bt.dot()
    assert dot.startswith("digraph") and '"node 1 go24"' in dot


def test_the_export_command(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    file = str(ROOT / "domains" / "five_rooms.tops")
    assert main(["export", file, "--goal", "room4", "--py-trees", "-"]) == 0
    shown = capsys.readouterr().out
    assert shown == behaviour_tree(build_tree(rltops.load(file), "room4")).ascii()
    assert main(["export", file, "--goal", "room4", "--py-trees", str(tmp_path / "bt.dot")]) == 0
    assert (tmp_path / "bt.dot").read_text().startswith("digraph")
    assert main(["export", file, "--goal", "room4", "--py-trees", str(tmp_path / "bt.pdf")]) == 2
    assert "use - (stdout) or a .txt, .dot, .svg, .png file name" in capsys.readouterr().err


def test_without_py_trees_it_is_one_line(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setitem(sys.modules, "py_trees", None)
    with pytest.raises(UsageError, match=r"pip install 'rltops\[bt\]'"):
        require_py_trees()


def test_the_docs_show_what_the_command_prints(rooms: tuple[Any, QLibrary]) -> None:
    text = (ROOT / "docs" / "behaviour-trees.md").read_text(encoding="utf-8")
    shown = text.split("--py-trees -`); `[o]`", 1)[1].split("```\n", 1)[1].split("```", 1)[0]
    assert shown == behaviour_tree(build_tree(rooms[0], "room4")).ascii()
    dot = behaviour_tree(build_tree(rooms[0], "room4")).dot()
    quoted = text.split("```dot\n", 1)[1].split("…", 1)[0]
    assert dot.startswith(quoted)


@pytest.mark.slow  # learns, in a fresh interpreter
def test_the_docs_example_runs() -> None:
    import re
    import subprocess

    text = (ROOT / "docs" / "behaviour-trees.md").read_text(encoding="utf-8")
    blocks = re.findall(r"```python\n(.*?)```", text, flags=re.S)
    assert blocks
    for block in blocks:
        proc = subprocess.run(
            [sys.executable, "-c", block], cwd=ROOT, capture_output=True, text=True, timeout=1200
        )
        assert proc.returncode == 0, proc.stderr
        assert proc.stdout.startswith("True ")


def test_a_continuous_world_is_refused_in_one_line() -> None:
    domain = rltops.load(ROOT / "domains" / "mountain_car.tops")
    goal = domain.goals[0].name
    with pytest.raises(UsageError, match="acts from Q-tables on a tabular world"):
        behaviour_tree(build_tree(domain, goal), make_environment(domain), QLibrary())
