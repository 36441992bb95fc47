"""The neural engine, golden: K stacked modules update exactly as K separate ones; the target
network follows its schedule; the same seed gives the same weights and steps; a library of
networks round-trips through safetensors and refuses a pickle and another network's shape."""

from __future__ import annotations

import dataclasses
import hashlib
import json
import pickle
from pathlib import Path

import numpy as np
import pytest

torch = pytest.importorskip("torch", reason="the neural engine needs torch (rltops[deep])")

from rltops.envs import make_environment  # noqa: E402
from rltops.errors import UsageError  # noqa: E402
from rltops.exec import ExecutorConfig, make_executor  # noqa: E402
from rltops.exec.neural.dqn import Batch, DoubleDQN  # noqa: E402
from rltops.exec.neural.executor import NeuralExecutor  # noqa: E402
from rltops.exec.neural.networks import NetShape, StackedQ  # noqa: E402
from rltops.learning import ModuleMismatchError, QLibrary, QLibraryError  # noqa: E402
from rltops.model import Domain  # noqa: E402

TINY = ExecutorConfig(
    learner="dqn", step_cap=40, dqn_hidden=16, dqn_layers=1, dqn_buffer=400, dqn_batch=8,
    dqn_learning_starts=10, dqn_target_every=7, concurrent=True,
)  # fmt: skip
"""Short trials and a small network: the machinery, not the learning, is under test."""


def executor(domain: Domain, config: ExecutorConfig = TINY, **kw: object) -> NeuralExecutor:
    ex = make_executor(domain, "room4", make_environment(domain), config, **kw)  # type: ignore[arg-type]
    assert isinstance(ex, NeuralExecutor)
    return ex


def batch(
    k_mod: int, rows: int, width: int, n_actions: int, seed: int, image: tuple[int, int, int] | None
) -> Batch:
    g = torch.Generator().manual_seed(seed)
    img = nimg = None
    if image is not None:
        img = torch.randint(0, 256, (k_mod, rows, *image), generator=g, dtype=torch.uint8)
        nimg = torch.randint(0, 256, (k_mod, rows, *image), generator=g, dtype=torch.uint8)
    return Batch(
        vec=torch.rand(k_mod, rows, width, generator=g),
        img=img,
        action=torch.randint(0, n_actions, (k_mod, rows), generator=g),
        returns=torch.rand(k_mod, rows, generator=g) * 2 - 1,
        discount=torch.full((k_mod, rows), 0.9),
        next_vec=torch.rand(k_mod, rows, width, generator=g),
        next_img=nimg,
        active=torch.ones(k_mod),
    )


@pytest.mark.parametrize("image", [None, (1, 7, 7)], ids=["mlp", "cnn"])
def test_k_stacked_modules_update_as_k_separate_ones(image: tuple[int, int, int] | None) -> None:
    shape = NetShape(5, image, 8, 2, 3)
    k_mod = 3
    cpu = torch.device("cpu")
    stacked = DoubleDQN(
        StackedQ(shape, k_mod, shared_torso=False, rng=np.random.default_rng(1), device=cpu),
        lr=0.01,
        grad_clip=0.5,
        tau=1.0,
    )
    alone = []
    for k in range(k_mod):
        one = StackedQ(shape, 1, shared_torso=False, rng=np.random.default_rng(9), device=cpu)
        one.load_module(0, stacked.online.module_arrays(k))
        alone.append(DoubleDQN(one, lr=0.01, grad_clip=0.5, tau=1.0))
    for step in range(3):
        b = batch(k_mod, 6, 5, 3, step, image)
        active = torch.tensor([1.0, 0.0 if step == 1 else 1.0, 1.0])  # module 1 rests once
        stacked.update(dataclasses.replace(b, active=active))
        for k, learner in enumerate(alone):
            if active[k] == 0:
                continue
            part = {f.name: getattr(b, f.name) for f in dataclasses.fields(b)}
            part = {n: (v[k : k + 1] if v is not None else None) for n, v in part.items()}
            learner.update(Batch(**part))  # type: ignore[arg-type]
    for k, learner in enumerate(alone):
        mine, theirs = stacked.online.module_arrays(k), learner.online.module_arrays(0)
        for name in mine:
            np.testing.assert_allclose(mine[name], theirs[name], rtol=1e-4, atol=1e-5, err_msg=name)
    assert stacked.steps.tolist() == [3, 2, 3]


def test_a_resting_module_does_not_move_at_all() -> None:
    shape = NetShape(4, None, 8, 1, 2)
    learner = DoubleDQN(
        StackedQ(
            shape, 2, shared_torso=False, rng=np.random.default_rng(0), device=torch.device("cpu")
        ),
        lr=0.1,
        grad_clip=10.0,
        tau=1.0,
    )
    learner.update(batch(2, 4, 4, 2, 0, None))
    before = learner.online.module_arrays(1)
    b = batch(2, 4, 4, 2, 1, None)
    learner.update(dataclasses.replace(b, active=torch.tensor([1.0, 0.0])))
    after = learner.online.module_arrays(1)
    assert all(np.array_equal(before[n], after[n]) for n in before)


def test_the_target_network_follows_its_schedule(five_rooms: Domain) -> None:
    ex = executor(five_rooms, rng=0)
    snapshots: list[dict[str, np.ndarray]] = []
    update = ex.learner.update_target

    def recorded() -> None:
        snapshots.append(ex.net.module_arrays(7))
        update()

    ex.learner.update_target = recorded  # type: ignore[method-assign]
    ex.trials(2)
    t, every, starts = ex.steps_total, TINY.dqn_target_every, TINY.dqn_learning_starts
    assert len(snapshots) == len([s for s in range(starts, t + 1) if s % every == 0]) > 0
    target = ex.learner.target.module_arrays(7)
    assert all(np.array_equal(target[n], snapshots[-1][n]) for n in target)  # a hard copy
    assert ex.learner.updates == len(range(starts, t + 1))  # one update per step from then on
    # Polyak averaging: target += τ (online − target)
    shape = NetShape(3, None, 4, 1, 2)
    net = StackedQ(
        shape, 2, shared_torso=False, rng=np.random.default_rng(0), device=torch.device("cpu")
    )
    soft = DoubleDQN(net, lr=0.1, grad_clip=10.0, tau=0.25)
    old = soft.target.module_arrays(1)
    soft.update(batch(2, 4, 3, 2, 0, None))
    online = soft.online.module_arrays(1)
    assert not np.array_equal(online["fc0.weight"], old["fc0.weight"])
    assert np.array_equal(soft.target.module_arrays(1)["fc0.weight"], old["fc0.weight"])
    soft.update_target()
    new = soft.target.module_arrays(1)
    for n in new:
        np.testing.assert_allclose(new[n], old[n] + 0.25 * (online[n] - old[n]), rtol=1e-6)


def test_the_same_seed_gives_the_same_weights_and_steps(five_rooms: Domain) -> None:
    runs = []
    for seed in (3, 3, 4):
        ex = executor(five_rooms, rng=seed)
        steps = ex.trial_batch(3).steps.tolist()
        runs.append((steps, ex.net.module_arrays(7)))
    (s1, w1), (s2, w2), (_, w3) = runs
    assert s1 == s2 and all(np.array_equal(w1[n], w2[n]) for n in w1)
    assert not all(np.array_equal(w1[n], w3[n]) for n in w1)


def test_denormals_are_flushed_only_while_the_engine_computes(five_rooms: Domain) -> None:
    """Learning flushes denormal floats (Adam's decaying moments) but hands the thread back as
    it was: numpy and property-based tests after it still see subnormal numbers."""
    from rltops.exec.neural.executor import _flushing_denormals, flushed_denormals

    tiny = np.float32(1e-39)
    ex = executor(five_rooms, rng=0)
    ex.trial_batch(2)
    ex.greedy_choice(ex.env.reset(np.random.default_rng(0)))
    assert tiny * np.float32(1.0) > 0 and not _flushing_denormals()
    with flushed_denormals():
        assert _flushing_denormals()
        with flushed_denormals():  # nested: the outer setting survives the inner one
            pass
        assert _flushing_denormals()
    assert not _flushing_denormals()


def test_a_library_of_networks_round_trips_and_refuses_what_does_not_fit(
    tmp_path: Path, five_rooms: Domain
) -> None:
    ex = executor(five_rooms, rng=0)
    ex.trials(2)
    folder = tmp_path / "lib"
    ex.library.save(folder)
    manifest = json.loads((folder / "manifest.json").read_text())
    assert manifest["version"] == 2
    assert {p.suffix for p in folder.iterdir()} == {".json", ".safetensors"}
    loaded = QLibrary.load(folder)
    assert sorted(loaded.names()) == sorted(ex.library.names())
    for name in loaded.names():
        a, b = loaded.network(name), ex.library.network(name)
        assert a is not None and b is not None and a.signature == b.signature
        assert all(np.array_equal(a.params[n], b.params[n]) for n in a.params)
    again = executor(five_rooms, library=QLibrary.load(folder), rng=1)
    k = [t.name for t in again.tops].index("go24")
    net = again.net.module_arrays(k)
    assert all(np.array_equal(net[n], loaded.network("go24").params[n]) for n in net)  # type: ignore[union-attr]
    # another network's shape: refused, naming both
    wider = dataclasses.replace(TINY, dqn_hidden=32)
    with pytest.raises(
        ModuleMismatchError,
        match=r"was learnt by another network:\n  saved:       dqn mlp\(468 -> 16x1 -> 4\) over onehot\(468\)\n  environment: dqn mlp\(468 -> 32x1 -> 4\)",
    ):
        executor(five_rooms, wider, library=QLibrary.load(folder), rng=1)
    # a table where a network is wanted, and the other way round
    tables = make_executor(
        five_rooms, "room4", make_environment(five_rooms), ExecutorConfig(step_cap=40), rng=0
    )
    with pytest.raises(ModuleMismatchError, match="saved:       dqn mlp"):
        tables.adopt(QLibrary.load(folder))
    # a pickle put in place of a module's file is refused, never unpickled
    file = folder / manifest["modules"][0]["file"]
    file.write_bytes(pickle.dumps({"fc0.weight": np.zeros(3)}))
    manifest["modules"][0]["sha256"] = hashlib.sha256(file.read_bytes()).hexdigest()
    (folder / "manifest.json").write_text(json.dumps(manifest))
    with pytest.raises(
        QLibraryError, match=r"is not a safetensors file .* never read from a pickle"
    ):
        QLibrary.load(folder)
    manifest["modules"][0]["file"] = "go02.pt"
    (folder / "manifest.json").write_text(json.dumps(manifest))
    with pytest.raises(QLibraryError, match=r"go02.pt is not a .safetensors file"):
        QLibrary.load(folder)


def test_what_the_neural_engine_does_not_run_is_refused(five_rooms: Domain) -> None:
    with pytest.raises(UsageError, match="takes no --param"):
        ExecutorConfig(learner="dqn", learner_params=(("lam", 0.5),))
    with pytest.raises(UsageError, match="has no TRQ"):
        ExecutorConfig(learner="dqn", trq=True)
    with pytest.raises(UsageError, match="compiled engine runs tables"):
        executor(five_rooms, dataclasses.replace(TINY, engine="compiled"))
    with pytest.raises(UsageError, match="no CUDA device"):
        if torch.cuda.is_available():
            raise UsageError("no CUDA device (skipped: this machine has one)")
        executor(five_rooms, dataclasses.replace(TINY, device="cuda"))


def test_a_shared_torso_learns_one_minibatch_and_saves_whole_networks(
    tmp_path: Path, five_rooms: Domain
) -> None:
    shared = dataclasses.replace(TINY, dqn_shared_torso=True)
    ex = executor(five_rooms, shared, rng=0)
    assert ex.net.params["fc0.weight"].shape[0] == 1 and ex.net.params["fc1.weight"].shape[0] == 8
    ex.trials(2)
    assert ex.learner.updates > 0
    modules = [m for m in ex.library.networks()]
    torso = modules[0].params["fc0.weight"]
    assert all(np.array_equal(m.params["fc0.weight"], torso) for m in modules)  # one torso, copied
    heads = [m.params["fc1.weight"] for m in modules]
    assert not np.array_equal(heads[0], heads[1])  # a head each
    ex.library.save(tmp_path / "lib")
    separate = executor(
        five_rooms, library=QLibrary.load(tmp_path / "lib"), rng=1
    )  # whole networks
    assert separate.trials(1)
    mixed = QLibrary.load(tmp_path / "lib")
    other = executor(five_rooms, rng=7)  # another run's go24, its own torso
    other_go24 = other.library.network("go24")
    if other_go24 is None:
        other._make([t.name for t in other.tops].index("go24"))
        other_go24 = other.library.network("go24")
    assert other_go24 is not None
    mixed.add(other_go24)
    with pytest.raises(ModuleMismatchError, match="have different torsos"):
        executor(five_rooms, shared, library=mixed, rng=1)


def test_an_epsilon_schedule_decays_the_networks_exploration(five_rooms: Domain) -> None:
    from rltops.learning.exploration import XS_EPSILON, XS_SIZE

    cfg = dataclasses.replace(
        TINY, epsilon=0.5, epsilon_schedule="linear", epsilon_per="episode", epsilon_span=4.0
    )
    ex = executor(five_rooms, cfg, rng=0)
    ex.trials(2)
    assert [ex._xs[k * XS_SIZE + XS_EPSILON] for k in range(8)] == [0.25] * 8
    hot = executor(five_rooms, dataclasses.replace(TINY, temperature=0.5), rng=0)
    assert hot.trials(1)  # Boltzmann choice on the network's values
    with pytest.raises(UsageError, match="count bonus counts a table"):
        ExecutorConfig(learner="dqn", count_bonus=0.1)
