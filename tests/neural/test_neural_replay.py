"""Relabelled replay and the encoders, golden: a hand-built transition gives each TOP of the
five-room plan its reward, termination and eligibility; n-step returns stop where the TOP's
episode ends; every space kind encodes as documented (numpy only: no torch needed)."""

from __future__ import annotations

import itertools

import numpy as np
import pytest

from rltops.errors import UsageError
from rltops.exec.neural.replay import Conditions, Replay
from rltops.exec.neural.spaces import (
    Box,
    DictSpace,
    Discrete,
    Encoder,
    MultiBinary,
    MultiDiscrete,
    TupleSpace,
    space_from,
)
from rltops.model import Atom, Domain


def room(r: int) -> frozenset[Atom]:
    return frozenset({Atom("room", (str(r),))})


def conditions(domain: Domain) -> Conditions:
    goal = domain.goal("room4").condition
    return Conditions(domain.tops, goal, domain.facts, domain.static_predicates)


def test_a_hand_built_transition_gives_each_top_its_relabelled_reward(five_rooms: Domain) -> None:
    cond = conditions(five_rooms)
    names = [t.name for t in five_rooms.tops]
    before, after = cond.bits(room(2))[None], cond.bits(room(4))[None]
    reward, terminal, eligible = cond.relabel(before, after)
    got = {
        n: (int(reward[0, k]), bool(terminal[0, k]), bool(eligible[0, k]))
        for k, n in enumerate(names)
    }
    assert got == {
        "go02": (-1, True, False),  # room(0) did not hold before: it does not learn from this
        "go20": (-1, True, True),  # pre-image room(2) left for room 4: failure
        "go12": (-1, True, False),
        "go21": (-1, True, True),
        "go32": (-1, True, False),
        "go23": (-1, True, True),
        "go42": (0, False, False),  # in its pre-image now, but it was not before
        "go24": (1, True, True),  # its post-condition: success, whoever acted
    }
    stay, _t, _e = cond.relabel(before, before)  # a step inside room 2: 0 for the room-2 TOPs
    assert [int(stay[0, names.index(n)]) for n in ("go20", "go21", "go23", "go24")] == [0] * 4
    reward, terminal, _ = cond.relabel(before, after, step_cost=True)  # the flat baseline's
    assert reward.tolist() == [[-1] * 8] and terminal.all()


def test_n_step_returns_stop_at_the_tops_termination(five_rooms: Domain) -> None:
    cond = conditions(five_rooms)
    names = [t.name for t in five_rooms.tops]
    k = names.index("go24")
    replay = Replay(8, 1, None, cond, len(names))
    path = [2, 2, 4, 4]  # a step in room 2, one into room 4, one inside room 4
    for step, (a, b) in enumerate(itertools.pairwise(path), start=1):
        bits = (cond.bits(room(a)), cond.bits(room(b)))
        learns = cond.relabel(bits[0][None], bits[1][None])[2][0]
        vec = np.array([step], dtype=np.float32)
        replay.add((vec, None), 0, (vec + 1, None), bits, k, (0, step), False, learns)
    index = np.zeros((len(names), 1), dtype=np.int64)  # every TOP's row: the first step
    active = np.ones(len(names), dtype=bool)
    ns = replay.n_step(index, active, 3, 0.9, step_cost=False)
    assert ns.returns[k, 0] == pytest.approx(0.9)  # 0 then +1 one step later, then stop
    assert ns.discount[k, 0] == 0.0 and ns.last[k, 0] == 1  # terminal: no bootstrap
    one = replay.n_step(index, active, 1, 0.9, step_cost=False)
    assert one.returns[k, 0] == 0.0 and one.discount[k, 0] == pytest.approx(0.9)
    assert one.last[k, 0] == 0
    # go42 learns from the last step only (the one that started in room 4), go24 from the two
    # that started in room 2, go02 from none
    assert replay.learns[: replay.size, names.index("go42")].tolist() == [False, False, True]
    rng = np.random.default_rng(0)
    sampled, had = replay.sample(rng, 16, active)
    assert had[k] and not had[names.index("go02")]
    assert set(sampled[k].tolist()) == {0, 1} and set(sampled[names.index("go42")]) == {2}


def test_the_pattern_table_relabels_as_the_bits_do(
    five_rooms: Domain, monkeypatch: pytest.MonkeyPatch
) -> None:
    """n-step returns read from the table of distinct patterns equal those relabelled from
    each sampled row's bits (the table is a cache, not another rule), for both rewards."""
    from rltops.exec.neural import replay as replay_module

    cond = conditions(five_rooms)
    n_mod = len(five_rooms.tops)
    rng = np.random.default_rng(3)
    replay = Replay(64, 1, None, cond, n_mod)
    rooms = rng.integers(0, 5, size=61)
    for step, (a, b) in enumerate(itertools.pairwise(rooms.tolist()), start=1):
        bits = (cond.bits(room(a)), cond.bits(room(b)))
        learns = cond.relabel(bits[0][None], bits[1][None])[2][0]
        vec = np.array([step], dtype=np.float32)
        trial = step // 17  # a few trials, so chains break
        replay.add((vec, None), 0, (vec + 1, None), bits, 0, (trial, step), step % 23 == 0, learns)
    index = rng.integers(0, replay.size, size=(n_mod, 12))
    active = np.ones(n_mod, dtype=bool)
    for step_cost in (False, True):
        table = replay.n_step(index, active, 4, 0.9, step_cost=step_cost)
        monkeypatch.setattr(replay_module, "TABLE_PATTERNS", 0)
        bits = replay.n_step(index, active, 4, 0.9, step_cost=step_cost)
        monkeypatch.undo()
        assert np.array_equal(table.returns, bits.returns)
        assert np.array_equal(table.discount, bits.discount)
        assert np.array_equal(table.last, bits.last)
    one = cond.relabel(cond.bits(room(2))[None], cond.bits(room(4))[None])
    assert one is cond.relabel(cond.bits(room(2))[None], cond.bits(room(4))[None])  # remembered
    assert not one[0].flags.writeable


def test_every_space_kind_encodes_as_documented() -> None:
    space = DictSpace(
        (
            ("direction", Discrete(4)),
            ("image", Box((7, 7, 3), (0.0,) * 147, (255.0,) * 147, "uint8")),
            ("pair", TupleSpace((MultiDiscrete((2, 3)), MultiBinary(2)))),
            ("speed", Box((1,), (-2.0,), (2.0,))),
        )
    )
    enc = Encoder(space)
    assert enc.width == 4 + 5 + 2 + 1 and enc.image_shape == (3, 7, 7)
    picture = np.arange(147, dtype=np.uint8).reshape(7, 7, 3)
    obs = {
        "direction": 2,
        "image": picture,
        "pair": (np.array([1, 2]), np.array([1, 0])),
        "speed": np.array([1.0]),
    }
    vec, img = enc.encode(obs)
    assert vec.tolist() == [0, 0, 1, 0, 0, 1, 0, 0, 1, 1, 0, 0.5]
    assert img is not None and img.shape == (3, 7, 7) and img[2, 0, 1] == picture[0, 1, 2]
    assert "dict(direction: onehot(4), image: image(3x7x7 uint8/255)" in enc.describe()
    with pytest.raises(UsageError, match="outside Discrete"):
        enc.encode({**obs, "direction": 4})
    with pytest.raises(UsageError, match="two images"):
        Encoder(TupleSpace((space.items[1][1], space.items[1][1])))
    small = Box((5, 5, 6), (0.0,) * 150, (1.0,) * 150, "uint8")  # too small for the CNN
    assert not small.image and Encoder(small).width == 150


def test_gymnasium_spaces_are_read_by_their_kind() -> None:
    spaces = pytest.importorskip("gymnasium.spaces", reason="needs the gym extra")
    space = spaces.Dict(
        {"b": spaces.Box(0, 255, (8, 8), np.uint8), "a": spaces.MultiDiscrete([3, 2])}
    )
    read = space_from(space)
    assert isinstance(read, DictSpace) and [k for k, _ in read.items] == ["a", "b"]
    assert Encoder(read).image_shape == (1, 8, 8)
    assert space_from(spaces.Discrete(3, start=1)) == Discrete(3, 1)
    with pytest.raises(UsageError, match="has no encoder"):
        space_from(spaces.Text(5))


def test_only_the_neural_engine_imports_torch() -> None:
    """``import rltops``, tables and the neural package's numpy parts load no torch."""
    import subprocess
    import sys

    code = (
        "import sys, rltops\n"
        "from rltops.envs import make_environment\n"
        "from rltops.exec import make_executor, ExecutorConfig\n"
        "import rltops.exec.neural, rltops.exec.neural.spaces, rltops.exec.neural.replay\n"
        "d = rltops.load('domains/five_rooms.tops')\n"
        "make_executor(d, 'room4', make_environment(d), ExecutorConfig(step_cap=5), rng=0).trials(1)\n"
        "print('torch' in sys.modules)\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "False"
