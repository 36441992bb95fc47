"""Shipped domains and experiment definitions are found without a source checkout's layout."""

from __future__ import annotations

from pathlib import Path

import pytest

from rltops import resources
from rltops.errors import UsageError
from rltops.studies.experiment import find_definition, load_experiment

ROOT = Path(__file__).resolve().parents[1]


def test_every_top_level_file_is_shipped() -> None:
    assert resources.shipped_domains() == sorted(p.stem for p in (ROOT / "domains").glob("*.tops"))
    definitions = sorted(p.stem for p in (ROOT / "experiments").glob("*.toml"))
    sweeps = [
        n for n in definitions if "[grid]" in (ROOT / "experiments" / f"{n}.toml").read_text()
    ]
    assert sweeps and len(sweeps) < len(definitions)
    assert resources.shipped_sweeps() == sweeps
    assert resources.shipped_experiments() == [n for n in definitions if n not in sweeps]
    five = resources.shipped_domain("five_rooms")
    assert five.read_bytes() == (ROOT / "domains" / "five_rooms.tops").read_bytes()
    assert resources.shipped_domain("five_rooms.tops") == five


def test_unknown_names_list_the_shipped_ones() -> None:
    with pytest.raises(UsageError, match=r"no shipped domain 'nope' \(shipped: blocks, "):
        resources.shipped_domain("nope")
    with pytest.raises(UsageError, match=r"no shipped experiment 'nope' \(shipped: hexapod, "):
        resources.shipped_experiment("nope")


def test_experiments_by_name_from_any_folder(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.chdir(tmp_path)
    (tmp_path / "paper").mkdir()  # a folder of that name does not hide the definition
    assert find_definition("paper") == resources.shipped_experiment("paper")
    spec = load_experiment("paper")
    assert (
        Path(spec.domain_path).read_bytes() == (ROOT / "domains" / "five_rooms.tops").read_bytes()
    )
    local = tmp_path / "experiments"
    local.mkdir()
    (local / "paper.toml").write_text("x", encoding="utf-8")
    assert find_definition("paper") == local / "paper.toml"  # the working directory's first
    with pytest.raises(UsageError, match="no experiment file sub/paper"):
        find_definition("sub/paper")


def test_a_missing_domain_file_points_at_the_shipped_one(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    import rltops

    monkeypatch.chdir(tmp_path)
    with pytest.raises(UsageError) as err:
        rltops.load("domains/five_rooms.tops")
    assert str(err.value) == (
        "cannot read domains/five_rooms.tops: No such file or directory "
        f"(the shipped domain five_rooms is {resources.shipped_domain('five_rooms')})"
    )
    with pytest.raises(UsageError) as err:
        rltops.load("mine.tops")
    assert str(err.value) == "cannot read mine.tops: No such file or directory"
