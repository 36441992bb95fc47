"""``rltops learn domains/minigrid.tops --goal mission --trials N --eval-episodes M --out DIR``
trains, evaluates greedily on new seeds and writes eval.json with MiniGrid's own figures."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

pytest.importorskip("torch", reason="the neural engine needs torch (rltops[deep])")
pytest.importorskip("minigrid", reason="the MiniGrid world needs rltops[minigrid]")

from rltops.cli import main


def test_learn_goal_mission_writes_eval_json(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "out"
    code = main(
        ["learn", "domains/minigrid.tops", "--goal", "mission", "--trials", "2",
         "--eval-episodes", "3", "--out", str(out), "--step-cap", "40", "--runs", "1"]
    )  # fmt: skip
    assert code == 0
    got = json.loads((out / "eval.json").read_text())
    assert got["environment"] == "MiniGrid-DoorKey-5x5-v0" and got["learner"] == "dqn"
    for key in ("success_rate", "mean_reward", "mean_length"):
        assert isinstance(got[key], float)
    assert 0.0 <= got["success_rate"] <= 1.0 and got["per_run"][0]["episodes"] == 3
    rows = (out / "trials.csv").read_text().splitlines()
    assert rows[0] == "run,trial,mission,steps,capped" and len(rows) == 3
    assert "use the key to open the door" in rows[1]
    assert "greedy on 3 new seeds" in capsys.readouterr().out


def test_eval_episodes_without_missions_is_refused(capsys: pytest.CaptureFixture[str]) -> None:
    code = main(["learn", "domains/five_rooms.tops", "--goal", "room4", "--eval-episodes", "3"])
    assert code != 0
    assert "--eval-episodes is for --goal mission" in capsys.readouterr().err


def test_goal_mission_on_a_world_without_missions_is_refused(
    capsys: pytest.CaptureFixture[str],
) -> None:
    code = main(["learn", "domains/five_rooms_view.tops", "--goal", "mission", "--trials", "1"])
    assert code != 0
    assert "gives no mission per episode" in capsys.readouterr().err


def test_modules_saved_in_one_minigrid_load_into_another_id(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """A module's state space is the egocentric view, not the id: DoorKey's modules load into
    another MiniGrid world seen the same way, and a different view size is refused."""
    import gymnasium

    from rltops.gym.minigrid import view_space_id

    root = Path("domains").resolve()
    seen = {
        view_space_id(gymnasium.make(i, **kw))
        for i, kw in (("MiniGrid-DoorKey-5x5-v0", {}), ("MiniGrid-Unlock-v0", {}))
    }
    small = view_space_id(gymnasium.make("MiniGrid-DoorKey-5x5-v0", agent_view_size=5))
    assert len(seen) == 1 and small not in seen
    lib = tmp_path / "lib"
    args = ["--goal", "mission", "--trials", "1", "--step-cap", "30", "--runs", "1"]
    assert main(["learn", "domains/minigrid.tops", *args, "--save", str(lib)]) == 0
    other = tmp_path / "doorkey6.tops"
    other.write_text(
        f'domain doorkey6\n\nimport "{root / "minigrid.tops"}"\n\n'
        'environment minigrid(id = "MiniGrid-DoorKey-6x6-v0")\n',
        encoding="utf-8",
    )
    capsys.readouterr()
    assert main(["learn", str(other), *args, "--load", str(lib / "run-000")]) == 0
    assert "another state space" not in capsys.readouterr().err


def test_goal_mission_on_a_fully_observed_world_names_its_goals(
    capsys: pytest.CaptureFixture[str],
) -> None:
    code = main(["learn", "domains/doorkey_tabular.tops", "--goal", "mission", "--trials", "1"])
    assert code == 1
    err = capsys.readouterr().err
    assert 'observe = "state"' in err and "goals: square" in err and "Traceback" not in err
