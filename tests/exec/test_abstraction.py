"""Per-TOP state abstraction: a TOP that sees some named features indexes its module by them."""

from __future__ import annotations

import dataclasses
import warnings
from pathlib import Path

import numpy as np
import pytest

import rltops
from rltops.envs import make_environment
from rltops.errors import AbstractionWarning, SourceError, UsageError
from rltops.exec import ExecutorConfig, PlanExecutor
from rltops.learning import ModuleMismatchError, QLibrary
from rltops.model import Domain
from rltops.studies.learn import learn

ROOT = Path(__file__).resolve().parents[2]


def seeing(domain: Domain, **sees: tuple[str, ...]) -> Domain:
    """The domain with TOP ``name`` seeing ``sees[name]`` (every TOP: ``sees["all"]``)."""
    everyone = sees.pop("all", None)
    tops = tuple(dataclasses.replace(t, sees=sees.get(t.name, everyone or ())) for t in domain.tops)
    return dataclasses.replace(domain, tops=tops)


def corridor(tmp_path: Path, rows: int) -> Domain:
    layout = tmp_path / f"corridor{rows}.txt"
    layout.write_text("######\n" + "#0001#\n" * rows + "######\n")
    return rltops.loads(
        "domain c\ntype Room = {0, 1}\npredicate room(r: Room) exclusive\n"
        "top go01 pre room(0) post room(1)\ngoal room1 = room(1)\n"
        f'environment gridworld(layout = "{layout}")\n'
    )


@pytest.mark.parametrize("engine", ["python", pytest.param("compiled", marks=pytest.mark.numba)])
def test_a_projected_table_is_indexed_by_the_seen_features(tmp_path: Path, engine: str) -> None:
    """One row: seeing x alone is the same state, relabelled; the learning is the same."""
    domain = corridor(tmp_path, 1)
    cfg = ExecutorConfig(learner="q", engine=engine)  # type: ignore[arg-type]
    full = PlanExecutor(domain, "room1", make_environment(domain), cfg, rng=5)
    env = make_environment(domain)
    seen = PlanExecutor(seeing(domain, go01=("x",)), "room1", env, cfg, rng=5)
    a, b = full.trial_batch(40), seen.trial_batch(40)
    assert a.steps.tolist() == b.steps.tolist() and int(a.steps.sum()) > 40
    q_full, q_seen = full.greedy_module(0).q, seen.greedy_module(0).q
    assert q_full.shape == (4, 4) and q_seen.shape == (6, 4)  # x = 0 .. 5 (the walls too)
    for s in range(env.n_states):
        x, _ = env.xy(s)
        assert q_seen[x].tolist() == q_full[s].tolist()
    assert not q_seen[0].any() and not q_seen[5].any()


def test_states_that_look_alike_share_one_row(tmp_path: Path) -> None:
    domain = corridor(tmp_path, 2)
    env = make_environment(domain)
    ex = PlanExecutor(seeing(domain, go01=("x",)), "room1", env, ExecutorConfig(), rng=2)
    ex.trial_batch(30)
    assert ex.greedy_module(0).q.shape == (6, 4)
    for x in (1, 2, 3):
        assert ex.greedy_choice(env.state_at(x, 1)) == ex.greedy_choice(env.state_at(x, 2))


def test_seeing_every_feature_gives_todays_numbers() -> None:
    """Five rooms, seed 0: every TOP seeing (y, x), the whole state relabelled, learns exactly
    what it learns without the clause (tests/exec/test_executor.py pins those numbers)."""
    domain = rltops.load(ROOT / "domains" / "five_rooms.tops")
    plain = learn(domain, "room4", ExecutorConfig(), trials=400, runs=1, seed=0)
    seen = learn(
        seeing(domain, all=("y", "x")), "room4", ExecutorConfig(), trials=400, runs=1, seed=0
    )
    assert plain.steps.tolist() == seen.steps.tolist()
    assert int(plain.steps.sum()) == 22586


def test_an_unknown_feature_is_an_error_naming_the_world_s() -> None:
    domain = rltops.load(ROOT / "domains" / "five_rooms.tops")
    with pytest.raises(
        UsageError,
        match=r"TOP go24 sees 'z', which the world does not have: the world's features are x, y",
    ):
        PlanExecutor(seeing(domain, go24=("z",)), "room4", make_environment(domain))


def test_the_manifest_keeps_the_feature_set_and_refuses_another(tmp_path: Path) -> None:
    domain = rltops.load(ROOT / "domains" / "five_rooms.tops")
    env = make_environment(domain)
    ex = PlanExecutor(seeing(domain, go24=("x", "y")), "room4", env, rng=0)
    ex.trial_batch(5)
    ex.library.save(tmp_path / "lib")
    loaded = QLibrary.load(tmp_path / "lib")
    sig = loaded["go24"].signature
    assert sig is not None and sig.features == ("x", "y") and sig.n_states == 30 * 21
    assert loaded["go02"].signature is not None and loaded["go02"].signature.features == ()
    again = PlanExecutor(seeing(domain, go24=("x", "y")), "room4", env, library=loaded, rng=1)
    k = [t.name for t in again.tops].index("go24")
    assert np.array_equal(again.greedy_module(k).q, loaded["go24"].to_array())
    with pytest.raises(ModuleMismatchError, match=r"go24 sees x, y\n  domain: go24 sees the whole"):
        PlanExecutor(domain, "room4", env, library=loaded, rng=1)  # refused before any trial


def test_a_wrong_claim_warns_once_with_an_example_and_a_right_one_does_not() -> None:
    pytest.importorskip("gymnasium", reason="Taxi is Gymnasium's")
    domain = rltops.load(ROOT / "domains" / "taxi.tops")
    right = {t.name: ("taxi_row", "taxi_col") for t in domain.tops if t.schema == "goto"}
    env = make_environment(domain)
    with warnings.catch_warnings():
        warnings.simplefilter("error", AbstractionWarning)
        PlanExecutor(seeing(domain, **right), "delivered", env, rng=0)
    # goto(R) seeing only the destination cannot tell where the taxi is
    wrong = {**right, "goto(R)": ("destination",)}
    with pytest.warns(AbstractionWarning) as caught:
        PlanExecutor(seeing(domain, **wrong), "delivered", env, rng=0)
    assert len(caught) == 1
    text = str(caught[0].message)
    assert text.startswith("TOP goto(R) sees destination, but its reinforcement tells apart")
    assert "destination=" in text and "gives 0, from state" in text and "+1" in text


def test_the_hexapod_names_its_bins() -> None:
    from rltops.envs.hexapod.task import BeaconTask

    task = BeaconTask(beacons=("a", "b"))
    names = [str(f) for f in task.named_features]
    assert names == ["upright:2", "sector_a:12", "distance_a:6", "sector_b:12", "distance_b:6"]
    table = task.feature_table()
    assert table[0].tolist() == [0, 0, 0, 0, 0]  # fallen
    assert table[100].tolist() == [1, 0, 1, 4, 3] and task.decode(100) == ((0, 1), (4, 3))
    legs = BeaconTask(mode="legs", beacons=())
    assert [f.name for f in legs.named_features] == ["upright", "legs", "progress"]
    assert legs.feature_table()[-1].tolist() == [1, 15, 4]


def test_gymnasium_worlds_name_their_features() -> None:
    pytest.importorskip("gymnasium", reason="the worlds are Gymnasium's")
    lake = rltops.loads(
        "domain f\npredicate at_goal\ntop go pre true post at_goal\ngoal g = at_goal\n"
        'environment gymnasium(id = "FrozenLake-v1", is_slippery = false, labels = "15: at_goal")\n'
    )
    env = make_environment(lake)
    assert [str(f) for f in env.features] == ["row:4", "col:4"]  # type: ignore[attr-defined]
    assert env.feature_table()[6].tolist() == [1, 2]  # type: ignore[attr-defined]
    taxi = rltops.load(ROOT / "domains" / "taxi.tops")
    names = [f.name for f in make_environment(taxi).features]  # type: ignore[attr-defined]
    assert names == ["taxi_row", "taxi_col", "passenger", "destination"]
    with pytest.raises(SourceError, match="features of 5 × 5 = 25 values"):
        bad = (
            (ROOT / "domains" / "taxi.tops").read_text().replace(", passenger:5, destination:4", "")
        )
        make_environment(rltops.loads(bad, name="taxi.tops"))


@pytest.mark.slow
@pytest.mark.numba
@pytest.mark.parametrize("concurrent", [False, True])
def test_taxi_abstraction_is_the_same_on_both_engines(concurrent: bool) -> None:
    pytest.importorskip("gymnasium", reason="Taxi is Gymnasium's")
    domain = rltops.load(ROOT / "domains" / "taxi.tops")
    cell = {t.name: ("taxi_row", "taxi_col") for t in domain.tops if t.schema == "goto"}
    abstract = seeing(domain, **cell)
    runs = []
    for engine in ("python", "compiled"):
        cfg = ExecutorConfig(engine=engine, concurrent=concurrent)  # type: ignore[arg-type]
        ex = PlanExecutor(abstract, "delivered", make_environment(domain), cfg, rng=3)
        steps = ex.trial_batch(60).steps.tolist()
        k = [t.name for t in ex.tops].index("goto(R)")
        runs.append((steps, ex.greedy_module(k).q.tobytes()))
    assert runs[0] == runs[1]
    assert len(runs[0][1]) == 25 * 6 * 8  # goto(R)'s table: the taxi's 25 cells × 6 actions
