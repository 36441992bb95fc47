"""The linear plan executor: what learns from a transition, saved modules, engines, pinned runs."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

import rltops
from rltops.envs import make_environment
from rltops.errors import SourceError, UsageError
from rltops.exec import Engine, ExecutorConfig, make_executor
from rltops.exec.continuous import ContinuousExecutor
from rltops.learning import ModuleMismatchError, QLibrary
from rltops.learning.linear import I_REPLACING as LR_REPLACING
from tests.continuous.lineworld import LINE_TOPS, LineWorld

MOUNTAIN_CAR = Path(__file__).resolve().parents[2] / "domains" / "mountain_car.tops"


def line(config: ExecutorConfig, **kwargs: object) -> ContinuousExecutor:
    domain = rltops.loads(LINE_TOPS)
    return ContinuousExecutor(domain, "end", LineWorld(), config, rng=5, **kwargs)  # type: ignore[arg-type]


def touched(ex: ContinuousExecutor) -> dict[str, bool]:
    return {t.name: bool(ex._view(k).any()) for k, t in enumerate(ex.tops)}


def test_concurrent_learning_moves_exactly_the_eligible_modules() -> None:
    ex = line(ExecutorConfig(concurrent=True, engine=Engine.PYTHON, epsilon=0.2))
    # idle's pre-image (never) holds nowhere: fed, it would learn −1 from every step
    before = ex.trials(1)[0]
    assert before.steps > 0
    assert touched(ex) == {"go_mid": True, "go_end": True, "idle": False}
    assert set(ex.library.names()) == {"go_mid", "go_end", "idle"}  # all made at the start


def test_a_module_learns_only_while_its_top_runs() -> None:
    ex = line(ExecutorConfig(engine=Engine.PYTHON, epsilon=0.2))
    ex.trials(1)
    assert touched(ex) == {"go_mid": True, "go_end": True, "idle": False}
    assert set(ex.library.names()) == {"go_mid", "go_end"}  # made when first run
    weights = {k: ex._view(k).copy() for k in range(3)}
    # a trial cut after one step never reaches the right half: go_end does not move
    short = line(ExecutorConfig(engine=Engine.PYTHON, epsilon=0.2, step_cap=1))
    short.trials(3)
    assert touched(short)["go_end"] is False
    del weights


def test_pinned_line_run() -> None:
    ex = line(ExecutorConfig(engine=Engine.PYTHON))
    assert ex.trial_batch(12).steps.tolist() == [13, 9, 13, 7, 11, 13, 7, 12, 9, 7, 9, 7]


def test_save_load_then_identical_further_learning(tmp_path: Path) -> None:
    config = ExecutorConfig(engine=Engine.PYTHON, learner="q-lambda")
    domain = rltops.loads(LINE_TOPS)
    first = ContinuousExecutor(domain, "end", LineWorld(), config, rng=1)  # type: ignore[arg-type]
    first.trials(15)
    first.library.save(tmp_path / "lib")
    loaded = QLibrary.load(tmp_path / "lib")
    runs = []
    for library in (first.library, loaded):
        ex = ContinuousExecutor(domain, "end", LineWorld(), config, library=library, rng=9)  # type: ignore[arg-type]
        steps = ex.trial_batch(10).steps.tolist()
        runs.append((steps, ex.w.copy()))
    assert runs[0][0] == runs[1][0]
    assert np.array_equal(runs[0][1], runs[1][1])
    manifest = (tmp_path / "lib" / "manifest.json").read_text()
    assert '"tiling": "8 tilings of x [0.0, 1.0] / 4; 1024 weights; fnv1a-32w-mix"' in manifest


def test_a_module_saved_with_another_tiling_is_refused(tmp_path: Path) -> None:
    ex = line(ExecutorConfig(engine=Engine.PYTHON))
    ex.trials(3)
    domain = rltops.loads(LINE_TOPS + "environment line(tilings = 4)\n")
    with pytest.raises(ModuleMismatchError, match="tiled by 8 tilings of x"):
        ContinuousExecutor(domain, "end", LineWorld(), library=ex.library)  # type: ignore[arg-type]


@pytest.mark.slow  # both engines, two learners: the linear loop compiled afresh (not cached)
@pytest.mark.numba
def test_mountain_car_pinned_and_both_engines_agree() -> None:
    domain = rltops.load(MOUNTAIN_CAR)
    results = []
    for engine in (Engine.PYTHON, Engine.COMPILED):
        for learner in ("c-trace", "sarsa-lambda"):
            config = ExecutorConfig(learner=learner, engine=engine, step_cap=3000)
            ex = make_executor(domain, "over_the_hill", make_environment(domain), config, rng=2)
            assert isinstance(ex, ContinuousExecutor) and ex.engine is engine
            batch = ex.trial_batch(6)
            results.append((learner, batch.steps.tolist(), ex.w.copy()))
    for (la, sa, wa), (lb, sb, wb) in zip(results[:2], results[2:], strict=True):
        assert la == lb and sa == sb and np.array_equal(wa, wb)
    assert results[0][1] == [2087, 318, 3000, 1536, 878, 315]
    assert results[1][1] == [2311, 1107, 445, 271, 276, 223]


@pytest.mark.slow
def test_greedy_success_after_learning() -> None:
    domain = rltops.load(MOUNTAIN_CAR)
    config = ExecutorConfig(learner="sarsa-lambda", beta=0.5, gamma=1.0, epsilon=0.0,
                            engine=Engine.PYTHON, step_cap=5000)  # fmt: skip
    ex = ContinuousExecutor(domain, "over_the_hill", make_environment(domain), config, rng=1)  # type: ignore[arg-type]
    ex.trials(20)
    got = ex.greedy_success(5, cap=1000)
    assert (got.episodes, got.reached) == (5, 5)
    assert got.mean_length == 142.4


@pytest.mark.parametrize(
    ("line_", "message"),
    [
        ("tilings = 0", "tilings must be a whole number ≥ 1, not 0"),
        ('resolution = "8, 8, 8"', "gives 3 sizes; the world has 2 features"),
        ('resolution = "speed: 4"', "resolution names 'speed', which the world does not have"),
        ('resolution = "8, x"', "resolution of velocity is not a whole number: 'x'"),
        ("colour = 3", "mountain_car has no parameter 'colour'"),
        ("charged = 0.2", "need 0 < swinging < charged"),
    ],
)
def test_environment_line_errors_point_at_it(tmp_path: Path, line_: str, message: str) -> None:
    text = MOUNTAIN_CAR.read_text().replace(
        'environment mountain_car(tilings = 8, resolution = "8, 8")',
        f"environment mountain_car({line_})",
    )
    path = tmp_path / "mc.tops"
    path.write_text(text)
    domain = rltops.load(path)
    with pytest.raises((SourceError, UsageError)) as caught:
        ex = make_executor(domain, "over_the_hill", make_environment(domain))
        del ex
    text_of = str(caught.value)
    assert message in text_of
    assert text_of.startswith(f"{path}:19:1: error:")
    assert f"environment mountain_car({line_})\n^" in text_of


def test_accumulating_traces_are_linear_only(five_rooms: object) -> None:
    from rltops.exec import PlanExecutor

    accumulating = (("replacing", False),)
    ex = line(ExecutorConfig(learner="sarsa-lambda", learner_params=accumulating))
    assert ex.li[LR_REPLACING] == 0
    assert line(ExecutorConfig(learner="sarsa-lambda")).li[LR_REPLACING] == 1
    domain = rltops.loads(LINE_TOPS)
    config = ExecutorConfig(learner="q-lambda", learner_params=accumulating)
    grid = make_environment(five_rooms)  # type: ignore[arg-type]
    with pytest.raises(UsageError, match=r"accumulating traces .* are for linear modules"):
        PlanExecutor(five_rooms, "room4", grid, config)  # type: ignore[arg-type]
    del domain


def test_step_cost_is_the_monolithic_baselines_and_continuous_only(five_rooms: object) -> None:
    from rltops.exec import PlanExecutor

    with pytest.raises(UsageError, match="the step-cost reward is the monolithic baseline's"):
        ExecutorConfig(monolithic_reward="step-cost")  # type: ignore[arg-type]
    config = ExecutorConfig(monolithic=True, monolithic_reward="step-cost")  # type: ignore[arg-type]
    with pytest.raises(UsageError, match="the step-cost reward runs on continuous worlds only"):
        PlanExecutor(five_rooms, "room4", make_environment(five_rooms), config)  # type: ignore[arg-type]


def test_initial_q_starts_fresh_modules_there(five_rooms: object) -> None:
    from rltops.exec import PlanExecutor

    ex = line(ExecutorConfig(initial_q=1.0, engine=Engine.PYTHON))
    assert ex._view(0).sum(axis=0).tolist() == [1024 / 8] * 2  # Q = 1 in every state
    grid = PlanExecutor(
        five_rooms, "room4", make_environment(five_rooms), ExecutorConfig(initial_q=1.0)
    )  # type: ignore[arg-type]
    assert float(grid._arrays.table(0).min()) == 1.0


@pytest.mark.slow
def test_learn_evaluates_continuous_runs_on_held_out_starts() -> None:
    from rltops.studies import learn

    domain = rltops.load(MOUNTAIN_CAR)
    config = ExecutorConfig(learner="sarsa-lambda", beta=0.5, gamma=0.99, epsilon=0.0,
                            initial_q=1.0, engine=Engine.PYTHON)  # fmt: skip
    result = learn(domain, "over_the_hill", config, trials=10, runs=1, seed=0, progress=False)
    summary = result.summary()
    held = {k: summary[k] for k in summary if k.startswith("held_out_")}
    assert held == {
        "held_out_episodes": 20,
        "held_out_reached_mean": 20.0,
        "held_out_mean_length": 152.85,
    }


def test_a_state_no_top_covers_is_a_clear_error() -> None:
    from rltops.errors import RltopsError

    text = LINE_TOPS.replace("top go_mid pre true       post right_half\n", "")
    ex = ContinuousExecutor(
        rltops.loads(text), "end", LineWorld(), ExecutorConfig(engine=Engine.PYTHON)
    )  # type: ignore[arg-type]
    with pytest.raises(
        RltopsError, match=r"no TOP of the plan applies in the high-level state met \(\[\]\)"
    ):
        ex.trials(1)


class NoisyLine(LineWorld):
    """A line world whose steps draw from the generator it was reset with (as the hexapod's)."""

    starts: list[float]

    def reset(self, seed: object = None, *, avoid: object = None) -> np.ndarray:
        self.rng = seed if isinstance(seed, np.random.Generator) else np.random.default_rng(0)
        self.x = float(self.rng.uniform(0.0, 0.3))
        self.starts.append(self.x)
        return np.array([self.x])

    def step(self, action: int) -> np.ndarray:
        self.rng.random()  # the world's own noise
        return super().step(action)


def test_held_out_starts_do_not_depend_on_earlier_episodes() -> None:
    world = NoisyLine()
    world.starts = []
    ex = ContinuousExecutor(
        rltops.loads(LINE_TOPS), "end", world, ExecutorConfig(engine=Engine.PYTHON), rng=0
    )  # type: ignore[arg-type]
    seen = []
    for cap in (1, 3, 50):
        world.starts.clear()
        ex.greedy_success(4, cap=cap)
        seen.append(list(world.starts))
    assert seen[0] == seen[1] == seen[2]
    other = ContinuousExecutor(
        rltops.loads(LINE_TOPS), "end", world, ExecutorConfig(engine=Engine.PYTHON), rng=1
    )  # type: ignore[arg-type]
    world.starts.clear()
    other.greedy_success(4, cap=1, seed=ex._eval_seed)
    assert world.starts == seen[0]  # one seed, one test set, whichever executor


def test_a_saved_linear_module_is_checked_like_a_table(tmp_path: Path) -> None:
    import json

    from rltops.learning.library import QLibraryError

    ex = line(ExecutorConfig(engine=Engine.PYTHON))
    ex.trials(3)
    folder = tmp_path / "lib"
    ex.library.save(folder)
    manifest = json.loads((folder / "manifest.json").read_text())
    entry = manifest["modules"][0]
    bad = dict(entry, tiling=8)
    (folder / "manifest.json").write_text(json.dumps({**manifest, "modules": [bad]}))
    with pytest.raises(QLibraryError, match="has tiling 8"):
        QLibrary.load(folder)
    wrong = dict(entry, n_states=2048)  # the weights are 1024 × 2
    (folder / "manifest.json").write_text(json.dumps({**manifest, "modules": [wrong]}))
    with pytest.raises(QLibraryError, match=r"table is float64 \(1024, 2\), the manifest says"):
        QLibrary.load(folder)
    data = (folder / entry["file"]).read_bytes()
    (folder / "manifest.json").write_text(json.dumps(manifest))
    (folder / entry["file"]).write_bytes(data[:-10])
    with pytest.raises(QLibraryError, match="checksum does not match"):
        QLibrary.load(folder)


def test_a_reused_module_explores_with_this_runs_epsilon(tmp_path: Path) -> None:
    first = line(ExecutorConfig(engine=Engine.PYTHON))
    first.trials(3)
    first.library.save(tmp_path / "lib")
    loaded = QLibrary.load(tmp_path / "lib")  # modules loaded with the default ε = 0.1
    ex = line(ExecutorConfig(engine=Engine.PYTHON, epsilon=0.0), library=loaded)
    assert ex._epsilons() == [0.0, 0.0, 0.0]


class TracedLine(LineWorld):
    """A line world that remembers where its last step started."""

    before = 0.0

    def step(self, action: int) -> np.ndarray:
        self.before = self.x
        return super().step(action)


def test_concurrent_modules_entering_their_pre_image_learn_from_fresh_tiles() -> None:
    import rltops.exec.linear_loop as loop

    text = LINE_TOPS.replace("top idle   pre never", "top extra  pre right_half")
    config = ExecutorConfig(concurrent=True, engine=Engine.PYTHON, epsilon=0.2)
    world = TracedLine()
    ex = ContinuousExecutor(rltops.loads(text), "end", world, config, rng=3)  # type: ignore[arg-type]
    wrong: list[int] = []
    calls: list[int] = []
    original = loop.linear_observe

    def spy(w, lp, li, tiles, p, k, n, *rest):  # type: ignore[no-untyped-def]
        want = ex._woff[k] + 2 * ex.codings[k].indices([world.before])
        calls.append(k)
        if tiles[p, k, :n].tolist() != want.tolist():
            wrong.append(k)
        return original(w, lp, li, tiles, p, k, n, *rest)

    loop.linear_observe = spy
    try:
        ex.trials(5)
    finally:
        loop.linear_observe = original
    assert 2 in calls  # extra learnt concurrently, entering its pre-image mid-trial
    assert wrong == []  # every transition learnt from the tiles of the state it started in
