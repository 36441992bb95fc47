"""A saved network's file replaced by a FIFO or a link to /dev/zero is refused unread (issue 30's
regular-files rule, for the neural engine's safetensors files too)."""

from __future__ import annotations

import os
from pathlib import Path

import pytest

pytest.importorskip("torch", reason="the neural engine needs torch (pip install 'rltops[deep]')")

import rltops
from rltops.exec import ExecutorConfig
from rltops.learning import QLibrary, QLibraryError

ROOT = Path(__file__).resolve().parents[2]


@pytest.mark.parametrize("kind", ["fifo", "dev-zero"])
def test_a_network_file_that_is_not_a_regular_file_is_refused_unread(
    tmp_path: Path, kind: str
) -> None:
    domain = rltops.load(ROOT / "domains" / "five_rooms.tops")
    result = rltops.learn(
        domain, "room4", ExecutorConfig(learner="dqn", step_cap=50), trials=1, runs=1
    )
    folder = tmp_path / "lib"
    result.runs[0].library.save(folder)
    network = next(folder.glob("*.safetensors"))
    network.unlink()
    if kind == "fifo":
        os.mkfifo(network)  # reading it would block for ever
    else:
        network.symlink_to("/dev/zero")  # reading it would never end
    with pytest.raises(QLibraryError, match=r"not a regular file"):
        QLibrary.load(folder)
