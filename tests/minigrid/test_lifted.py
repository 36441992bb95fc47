"""Modules lifted over colour (``dqn_lifted``): a ground TOP's lift names its group and relabels
its view so its own colours come first; the engine ties a group's networks (equal weights,
summed gradients, one Adam step), so "go to the red key" and "go to the blue key" are one
network; a library's module for one colour serves another; worlds without a symmetry, and
views without an image, are refused in one line."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
import pytest

pytest.importorskip("torch", reason="the neural engine needs torch (rltops[deep])")
pytest.importorskip("minigrid", reason="the MiniGrid world needs rltops[minigrid]")

import rltops
from rltops.cli import main
from rltops.envs import make_environment
from rltops.errors import UsageError
from rltops.exec import ExecutorConfig
from rltops.exec.lifting import Lift, colour_lift, relabel
from rltops.exec.neural.missions import MissionExecutor
from rltops.learning import QLibrary

COLOURS = ("red", "green", "blue", "purple", "yellow", "grey")  # MiniGrid's codes 0..5
KINDS = (4, 5, 6, 7)  # door, key, ball, box
DOMAIN = Path("domains/minigrid.tops")


def lift(schema: str, *args: str) -> Lift | None:
    return colour_lift(schema, args, COLOURS, channel=1, where_channel=0, where_values=KINDS)


def test_a_tops_colours_come_first_and_name_its_group() -> None:
    blue = lift("go_to", "key", "blue")
    assert blue is not None and blue.key == "go_to(key, #0)"
    assert blue.table == (1, 2, 0, 3, 4, 5)  # blue → 0; red, green, purple… after, in order
    red = lift("go_to", "key", "red")
    assert red is not None and red.key == blue.key and red.identity
    pair = lift("put_next", "ball", "yellow", "box", "red")
    assert pair is not None and pair.key == "put_next(ball, #0, box, #1)"
    assert pair.table == (1, 2, 3, 4, 0, 5)
    same = lift("put_next", "ball", "red", "box", "red")
    assert same is not None and same.key == "put_next(ball, #0, box, #0)" != pair.key
    assert lift("drop") is None and lift("go_to_goal") is None
    with pytest.raises(ValueError, match="permute"):
        Lift("x", 1, (0, 0), 0, (5,))


def test_only_coloured_things_are_relabelled() -> None:
    image = np.zeros((3, 2, 2), dtype=np.uint8)  # C × H × W: object, colour, state
    image[:, 0, 0] = (5, 2, 0)  # a blue key
    image[:, 0, 1] = (2, 5, 0)  # a grey wall: not a thing, kept
    image[:, 1, 0] = (1, 0, 0)  # an empty cell (colour code 0): kept
    image[:, 1, 1] = (4, 0, 2)  # a red locked door
    blue = lift("go_to", "key", "blue")
    assert blue is not None
    out = relabel(image, blue)
    assert out[1].tolist() == [[0, 5], [0, 1]]
    assert out[[0, 2]].tolist() == image[[0, 2]].tolist() and image[1, 0, 0] == 2  # a copy


def test_two_colourings_of_one_world_read_the_same(tmp_path: Path) -> None:
    views = []
    for colour, letter in (("red", "r"), ("blue", "b")):
        (tmp_path / "mine.txt").write_text(
            f"############\n##A>..K{letter}..##\n##........##\n############\n"
        )
        text = DOMAIN.read_text().replace(
            'environment minigrid(id = "MiniGrid-DoorKey-5x5-v0")',
            f'environment minigrid(layout = "mine.txt", mission = "pick up the {colour} key")',
        )
        (tmp_path / "d.tops").write_text(text)
        domain = rltops.load(str(tmp_path / "d.tops"))
        env = make_environment(domain)
        obs = env.reset(np.random.default_rng(0))
        top = next(t for t in domain.tops if t.name == f"go_to(key,{colour})")
        got = env.lift(top)
        image = np.ascontiguousarray(np.asarray(obs["image"]).transpose(2, 0, 1))
        views.append((image, relabel(image, got)))
    (red_raw, red_seen), (blue_raw, blue_seen) = views
    assert not np.array_equal(red_raw, blue_raw)
    np.testing.assert_array_equal(red_seen, blue_seen)


def executor(seed: int = 0, *, lifted: bool = True, library: QLibrary | None = None,
             env_id: str = "MiniGrid-Unlock-v0", shared: bool = True) -> Any:  # fmt: skip
    text = DOMAIN.read_text().replace("MiniGrid-DoorKey-5x5-v0", env_id)
    domain = rltops.loads(text, name=str(DOMAIN))
    config = ExecutorConfig(
        learner="dqn", dqn_shared_torso=shared, dqn_lifted=lifted, concurrent=True,
        step_cap=40, dqn_learning_starts=10, dqn_batch=8, dqn_buffer=2000, epsilon=0.5,
    )  # fmt: skip
    return MissionExecutor(
        domain, make_environment(domain), config, library=library,
        rng=np.random.default_rng([seed, 0]),
    )  # fmt: skip


def members(ex: Any) -> dict[int, list[int]]:
    out: dict[int, list[int]] = {}
    for k, g in enumerate(ex.lifted.groups.tolist()):
        out.setdefault(g, []).append(k)
    return out


@pytest.mark.parametrize("shared", [True, False])
def test_a_groups_networks_stay_one_as_they_learn(shared: bool) -> None:
    ex = executor(shared=shared)
    start = {k: ex.net.module_arrays(k) for k in range(ex.n_modules)}
    for _ in range(8):
        ex.trial()
    groups = members(ex)
    assert len(groups) < ex.n_modules  # some TOPs differ only by colour
    tied = [ks for ks in groups.values() if len(ks) > 1]
    assert tied
    for ks in tied:
        first = ex.net.module_arrays(ks[0])
        for k in ks[1:]:
            for name, value in ex.net.module_arrays(k).items():
                np.testing.assert_array_equal(value, first[name])
            assert ex.learner.steps[k] == ex.learner.steps[ks[0]]
    learnt = [k for k in start if ex.learner.steps[k] > 0]
    assert learnt
    k = learnt[0]
    head = ex.shape.head()[0]
    assert not np.array_equal(ex.net.module_arrays(k)[head], start[k][head])


def test_unlifted_modules_are_their_own() -> None:
    ex = executor(lifted=False)
    for _ in range(4):
        ex.trial()
    assert len(members(ex)) == ex.n_modules and ex.learner.tie is None
    assert all("lifted" not in sig.network for sig in ex._signatures)


def test_tied_gradients_are_the_members_sum() -> None:
    ex = executor(shared=False)
    for _ in range(6):
        ex.trial()
    tied = next(ks for ks in members(ex).values() if len(ks) > 1)
    learner = ex.learner
    index, active = ex.replay.sample(np.random.default_rng(3), 8, np.ones(ex.n_modules, bool))
    batch = ex._batch_tensors(index, active, None)
    for grad in learner.online.grad.values():
        grad.zero_()
    learner.losses(batch).sum().backward()
    own = learner.online.grad[True].clone()
    summed = learner._tied(batch.active.detach())
    expect = sum(own[k] for k in tied)
    for k in tied:
        np.testing.assert_allclose(learner.online.grad[True][k].numpy(), expect.numpy(), rtol=1e-6)
    assert bool(summed[tied[0]]) == any(bool(active[k]) for k in tied)


def test_the_same_seed_learns_the_same_lifted() -> None:
    a, b = executor(), executor()
    assert [a.trial().steps for _ in range(4)] == [b.trial().steps for _ in range(4)]
    for name, t in a.net.flat.items():
        np.testing.assert_array_equal(t.detach().numpy(), b.net.flat[name].detach().numpy())


def test_one_colours_module_serves_another(tmp_path: Path) -> None:
    source = executor(env_id="MiniGrid-DoorKey-5x5-v0")  # DoorKey's keys and doors are yellow
    for _ in range(3):
        source.trial()
    source._sync()
    source.library.save(tmp_path / "lib")
    yellow = source.library.network("go_to(key,yellow)")
    assert yellow is not None and "lifted as go_to(key, #0)" in yellow.signature.network
    target = executor(env_id="MiniGrid-Unlock-v0", library=QLibrary.load(tmp_path / "lib"))
    keys = [k for k, t in enumerate(target.tops) if t.schema == "go_to" and t.args[0] == "key"]
    assert keys  # Unlock's first mission: open the door of some colour, with its key
    for k in keys:
        for name, value in target.net.module_arrays(k).items():
            np.testing.assert_array_equal(value, yellow.params[name])


def test_worlds_without_a_symmetry_are_refused() -> None:
    domain = rltops.load("domains/five_rooms_view.tops")
    config = ExecutorConfig(learner="dqn", dqn_lifted=True)
    from rltops.exec.neural.executor import NeuralExecutor

    with pytest.raises(UsageError, match="declares none"):
        NeuralExecutor(domain, domain.goals[0].name, make_environment(domain), config)


def test_a_flattened_view_is_refused() -> None:
    with pytest.raises(UsageError, match="relabels the view's image"):
        text = DOMAIN.read_text()
        domain = rltops.loads(text, name=str(DOMAIN))
        config = ExecutorConfig(learner="dqn", dqn_lifted=True, dqn_cnn=False)
        MissionExecutor(domain, make_environment(domain), config, rng=0)


@pytest.mark.parametrize(("flag", "lifted"), [(None, True), ("--no-dqn-lifted", False)])
def test_missions_lift_by_default_from_the_command_line(
    tmp_path: Path, flag: str | None, lifted: bool
) -> None:
    import json

    out = tmp_path / "out"
    args = ["learn", str(DOMAIN), "--goal", "mission", "--trials", "2", "--eval-episodes", "2",
            "--out", str(out), "--step-cap", "30", "--runs", "1"]  # fmt: skip
    assert main([*args, *([flag] if flag else [])]) == 0
    assert json.loads((out / "eval.json").read_text())["lifted"] is lifted


def test_a_group_explores_as_one() -> None:
    from rltops.learning.exploration import XS_EPSILON, XS_SIZE

    text = DOMAIN.read_text().replace("MiniGrid-DoorKey-5x5-v0", "MiniGrid-Unlock-v0")
    domain = rltops.loads(text, name=str(DOMAIN))
    config = ExecutorConfig(
        learner="dqn", dqn_shared_torso=True, dqn_lifted=True, step_cap=40,
        dqn_learning_starts=10, dqn_batch=8, dqn_buffer=2000, epsilon=1.0,
        epsilon_schedule="linear", epsilon_per="step", epsilon_span=500, epsilon_floor=0.05,
    )  # fmt: skip
    ex = MissionExecutor(domain, make_environment(domain), config, rng=np.random.default_rng(0))
    for _ in range(6):
        ex.trial()
    eps = [float(ex._xs[k * XS_SIZE + XS_EPSILON]) for k in range(ex.n_modules)]
    tied = [ks for ks in members(ex).values() if len(ks) > 1]
    assert tied and any(eps[ks[0]] < 1.0 for ks in tied)
    for ks in tied:
        assert len({eps[k] for k in ks}) == 1  # every colour's TOP at the group's ε


def test_one_minibatch_relabelled_per_table_reads_as_per_module() -> None:
    import torch

    ex = executor()
    for _ in range(3):
        ex.trial()
    assert ex.lifted.any and ex.net.shared
    rp = ex.replay
    rows = np.arange(min(rp.size, 16))
    img = torch.from_numpy(rp.img[rows][None])  # one minibatch for every module: 1 × B × …
    vec = torch.from_numpy(rp.vec[rows][None])
    versions, which = ex.lifted.per_table(img)
    assert versions.shape[0] < ex.n_modules  # fewer relabellings than modules
    with torch.no_grad():
        shared = ex.net.forward(vec, versions, img_rows=which)
        own = ex.lifted.per_module(img.expand(ex.n_modules, *img.shape[1:]))
        each = ex.net.forward(vec.expand(ex.n_modules, -1, -1), own)
    np.testing.assert_allclose(shared.numpy(), each.numpy(), rtol=1e-5, atol=1e-6)


def test_lifting_the_monolithic_baseline_is_refused_by_the_settings() -> None:
    with pytest.raises(UsageError, match="monolithic baseline has one"):
        ExecutorConfig(learner="dqn", dqn_lifted=True, monolithic=True)
