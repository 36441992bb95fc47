"""TRQ: plan values by SMDP Q-learning, goal-specific values with the exit's pseudo-reward."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

import rltops
from rltops.envs import make_environment
from rltops.errors import UsageError
from rltops.exec import ExecutorConfig, PlanExecutor
from rltops.exec import kernel as K
from rltops.learning import QLibrary
from rltops.learning.arrays import Buffer, LearnerArrays, LearnerSpec
from rltops.learning.rules import Q_LEARNING

ROOT = Path(__file__).resolve().parents[2]
B, G = 0.5, 0.9
E = 2  # the gridworld's east


def test_close_option_is_one_smdp_q_learning_step() -> None:
    pv = Buffer("d", 6, fill=1.0)  # 3 high-level states × 2 TOPs, optimistic
    st = Buffer("q", K.ST_SIZE)
    st.py[K.ST_OPT_H], st.py[K.ST_OPT_K], st.py[K.ST_OPT_T] = 2, 1, 3
    K.close_option(pv.py, st.py, 0.5, 2, 0.1, 0.9)
    # P(2, 1) += β (γ³ V − P) = 1 + 0.1 (0.729 · 0.5 − 1)
    assert pv.np[2 * 2 + 1] == pytest.approx(0.93645, abs=1e-15)
    assert pv.np[[0, 1, 2, 3, 4]].tolist() == [1.0] * 5
    assert (st.py[K.ST_OPT_K], st.py[K.ST_OPT_T]) == (-1, 0)


def test_plan_choice_and_exit_value_read_the_best_candidate() -> None:
    n_mod, width, n_s, n_a = 3, 4, 2, 2
    choices = Buffer("q", n_s * width, fill=-1)
    choices.np[:] = [0, 2, 0, -1, 1, 1, -1, -1]  # state 0: h 0, TOPs 2 then 0; state 1: h 1, TOP 1
    pv = Buffer("d", 2 * n_mod)
    pv.np[:] = [0.3, 0.0, 0.7, 0.0, 0.2, 0.0]
    goal = Buffer("b", n_s)
    active = Buffer("q", n_s)
    active.np[:] = [2, 1]
    g = LearnerArrays(LearnerSpec(Q_LEARNING, 0.1, 0.9), n_mod, n_s, n_a)
    g.table(2)[0] = [0.25, 0.5]
    g.table(0)[0] = [0.9, 0.9]
    proj = Buffer("q", n_mod * n_s)
    proj.np[:] = [0, 1] * n_mod  # every module sees both states as they are

    def exit_value(s: int) -> float:
        return K.exit_value(  # type: ignore[no-any-return]
            g.floats.py, g.ints.py, proj.py, pv.py, choices.py, goal.py, active.py, s,
            (n_mod, n_s, n_a),
        )  # fmt: skip

    assert K.plan_choice(pv.py, choices.py, 0, width, n_mod) == 2  # P(0, 2) = 0.7 > P(0, 0)
    assert K.plan_value(pv.py, choices.py, goal.py, active.py, 0, width, n_mod) == 0.7
    # the exit value is the chosen TOP's goal-specific value there: max G(2, 0, ·) = 0.5
    assert exit_value(0) == 0.5
    pv.np[0] = 0.8  # now TOP 0 is preferred in h 0
    assert K.plan_choice(pv.py, choices.py, 0, width, n_mod) == 0
    assert exit_value(0) == 0.9
    goal.np[1] = 1
    assert exit_value(1) == 1.0


def test_act_trq_follows_goal_values_and_breaks_their_ties_by_the_behaviour() -> None:
    q = [0.1, 0.9, 0.5, 0.5]
    g = [0.2, 0.0, 0.2, 0.2]  # ties among 0, 2, 3; Q prefers 2 and 3 (tied), then u picks
    assert K.act_trq(q, g, 0, 4, 0.99, 0.0, 0.0, 1.0, True) == 2
    assert K.act_trq(q, g, 0, 4, 0.0, 0.0, 0.0, 1.0, False) == 2
    assert K.act_trq(q, g, 0, 4, 0.99, 0.0, 0.0, 1.0, False) == 3
    assert K.act_trq(q, [0.0] * 4, 0, 4, 0.0, 0.0, 0.0, 1.0, True) == 1  # no goal values: Q


CORRIDOR = """domain corridor
type Room = {0, 1, 2}
predicate room(r: Room) exclusive
top go01 pre room(0) post room(1)
top go12 pre room(1) post room(2)
goal room2 = room(2)
environment gridworld(layout = "LAYOUT")
"""


@pytest.mark.parametrize("engine", ["python", pytest.param("compiled", marks=pytest.mark.numba)])
def test_trq_updates_by_hand_on_a_corridor(tmp_path: Path, engine: str) -> None:
    """Cells x = 1..4: room 0, room 1, room 1, room 2; both TOPs walk east (fixed policies,
    so only the goal-specific and plan values learn); Q-learning, β = 0.5, γ = 0.9."""
    layout = tmp_path / "corridor.txt"
    layout.write_text("######\n#0112#\n######\n")
    domain = rltops.loads(CORRIDOR.replace("LAYOUT", str(layout)))
    env = make_environment(domain)
    cfg = ExecutorConfig(trq=True, learner="q", beta=B, gamma=G, engine=engine)  # type: ignore[arg-type]
    ex = PlanExecutor(domain, "room2", env, cfg, rng=0)
    for top in ("go01", "go12"):
        ex.use_policy(top, lambda s: E)
    room = {str(a): a for s in range(env.n_states) for a in env.state_atoms(s)}
    h0, h1 = frozenset({room["room(0)"]}), frozenset({room["room(1)"]})

    assert ex.trial(start=0).steps == 3
    g01, g12 = ex.goal_values("go01"), ex.goal_values("go12")
    # go01 exits at x = 2 where go12 is worth max G(go12, 1, ·) = 0: nothing yet
    assert g01[0].tolist() == [0.0] * 4
    # go12: (1, E) → 2 bootstraps γ max G(go12, 2) = 0; (2, E) → goal: β (1 − 0)
    assert g12[1, E] == 0.0 and g12[2, E] == B
    # options: go01 for 1 step into h1, where P(h1, go12) = 1 (optimistic); go12 2 steps to the goal
    plan = ex.plan_values()
    assert plan[(h0, "go01")] == pytest.approx(1 + B * (G * 1.0 - 1), abs=1e-15)  # 0.95
    assert plan[(h1, "go12")] == pytest.approx(1 + B * (G**2 - 1), abs=1e-15)  # 0.905

    ex.trial(start=0)
    assert g12[1, E] == pytest.approx(B * G * B, abs=1e-15)  # 0.225
    assert g12[2, E] == pytest.approx(B + B * (1 - B), abs=1e-15)  # 0.75
    assert g01[0, E] == 0.0  # its exit value, max G(go12, 1, ·), was still 0 when it exited
    plan = ex.plan_values()
    assert plan[(h0, "go01")] == pytest.approx(0.95 + B * (G * 0.905 - 0.95), abs=1e-15)

    ex.trial(start=0)
    assert g01[0, E] == pytest.approx(B * 0.225, abs=1e-15)  # the pseudo-reward at the exit


def test_trq_refuses_a_monolithic_learner_and_needs_trq_for_its_values() -> None:
    with pytest.raises(UsageError, match="TRQ"):
        ExecutorConfig(trq=True, monolithic=True)
    domain = rltops.load(ROOT / "domains" / "partition_hall.tops")
    ex = PlanExecutor(domain, "room2", make_environment(domain), rng=0)
    with pytest.raises(UsageError, match="only with TRQ"):
        ex.goal_values("go01")


def test_trq_cuts_the_corner_on_the_partition_hall() -> None:
    """Seeded, pinned: after 2,000 trials with ε = 0.5, greedy paths from room 0 are 1.71 ×
    the BFS distance without TRQ (the behaviours' own optimum is 1.60 ×), 1.41 × with it."""
    domain = rltops.load(ROOT / "domains" / "partition_hall.tops")
    ratios = {}
    for trq in (False, True):
        env = make_environment(domain)
        ex = PlanExecutor(domain, "room2", env, ExecutorConfig(trq=trq, epsilon=0.5), rng=3)
        ex.trial_batch(2000)
        dist = env.distances_to_room(2)
        room0 = [s for s in range(env.n_states) if env.room_of[s] == 0]
        lengths = ex.greedy_lengths(room0)
        ratios[trq] = float(np.sum(lengths) / np.sum([dist[s] for s in room0]))
    assert ratios == {False: 1.7053140096618358, True: 1.41256038647343}


def test_goal_specific_values_are_saved_apart_and_resumed(tmp_path: Path) -> None:
    domain = rltops.load(ROOT / "domains" / "partition_hall.tops")
    env = make_environment(domain)
    ex = PlanExecutor(domain, "room2", env, ExecutorConfig(trq=True), rng=1)
    ex.trial_batch(30)
    ex.library.save(tmp_path / "lib")
    loaded = QLibrary.load(tmp_path / "lib")
    assert set(loaded.names()) == set(ex.library.names())  # the re-usable modules, as ever
    values = loaded.goals["room2"]
    assert set(values.modules) == {t for t in ex.library.names()}
    for top, module in values.modules.items():
        assert np.array_equal(module.to_array(), ex.goal_values(top))
        assert not np.array_equal(module.to_array(), loaded[top].to_array())
    plan = {
        (frozenset(str(a) for a in atoms), top): v for (atoms, top), v in ex.plan_values().items()
    }
    assert values.plan == plan and plan
    # a run of the same goal starts from them (its tree grown up front, to list them at once);
    # one of another goal ignores them
    cfg = ExecutorConfig(trq=True, mode="universal")
    again = PlanExecutor(domain, "room2", make_environment(domain), cfg, library=loaded, rng=2)
    for top in values.modules:
        assert np.array_equal(again.goal_values(top), values.modules[top].to_array())
    assert again.plan_values() == ex.plan_values()
    other = PlanExecutor(
        domain, "room0", make_environment(domain), ExecutorConfig(trq=True), library=loaded, rng=2
    )
    assert not other.goal_values("go10").any()


def test_trq_from_the_command_line(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    from rltops.cli import main

    domain = str(ROOT / "domains" / "partition_hall.tops")
    lib = tmp_path / "lib"
    args = ["learn", domain, "--goal", "room2", "--trq", "--starts", "anywhere", "--runs", "1"]
    assert main([*args, "--trials", "30", "--jobs", "1", "--save", str(lib), "--no-eval"]) == 0
    manifest = (lib / "run-000" / "manifest.json").read_text()
    assert '"goals"' in manifest and '"goal": "room2"' in manifest
    capsys.readouterr()
    code = main(["run", domain, "--goal", "room2", "--load", str(lib), "--start", "1,1"])
    out = capsys.readouterr().out
    assert "with TRQ's goal-specific values" in out and code == 0, out
    main(["run", domain, "--goal", "room2", "--load", str(lib), "--start", "1,1", "--no-trq"])
    assert "TRQ" not in capsys.readouterr().out.splitlines()[-1]


def test_the_shipped_trq_experiments_parse() -> None:
    from rltops.studies.experiment import load_experiment

    spec = load_experiment("partition_hall")
    trq = {c.name: c.phases[0].config.trq for c in spec.configs}
    assert trq == {
        "tops": False,
        "trq": True,
        "tops-paper-eps": False,
        "trq-paper-eps": True,
        "tops-reuse": False,
        "trq-reuse": True,
    }
    assert [c.phases[0].config.trq for c in load_experiment("two_routes").configs] == [
        False,
        True,
        False,
        True,
    ]
    five = load_experiment("trq_five_rooms")
    assert [c.phases[0].config.trq for c in five.configs] == [False, True, False, True]


def test_trq_chooses_between_two_plans() -> None:
    """Two TOPs achieve a node one level up from room 0; the tree runs the first (go01), TRQ
    learns the shorter (go02) from most cells.  Seeded, pinned: greedy paths from room 0 after
    2,000 trials are 1.53 × the shortest without TRQ and 1.31 × with it."""
    domain = rltops.load(ROOT / "domains" / "two_routes.tops")
    ratios, plans = {}, {}
    for trq in (False, True):
        env = make_environment(domain)
        ex = PlanExecutor(domain, "room3", env, ExecutorConfig(trq=trq), rng=0)
        ex.trial_batch(2000)
        dist = env.distances_to_room(3)
        room0 = [s for s in range(env.n_states) if env.room_of[s] == 0]
        ratios[trq] = float(np.sum(ex.greedy_lengths(room0)) / np.sum([dist[s] for s in room0]))
        plans[trq] = {ex.active_top(s).name for s in room0}  # type: ignore[union-attr]
    assert plans == {False: {"go01"}, True: {"go02"}}
    assert ratios == {False: 1.529284164859002, True: 1.3138105567606653}
