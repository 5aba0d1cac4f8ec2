"""Every model-file reader gives one clear error for a broken or missing TOML file."""

from __future__ import annotations

from pathlib import Path

import pytest

from cosim.errors import ModelError
from cosim.kinematics import BoomKinematics
from cosim.mechanics.data import MechanicsData
from cosim.mission import load_scenario
from cosim.studies.sweep import Sweep
from cosim.system import load_system

READERS = [
    ("machine file", BoomKinematics.from_toml),
    ("machine file", MechanicsData.from_toml),
    ("scenario", load_scenario),
    ("system file", load_system),
    ("sweep file", Sweep.from_toml),
]


@pytest.mark.parametrize(("what", "reader"), READERS, ids=[r[1].__qualname__ for r in READERS])
def test_broken_toml_names_the_file(tmp_path: Path, what: str, reader) -> None:
    bad = tmp_path / "broken.toml"
    bad.write_text("[kinematics\njoints = 3\n")
    with pytest.raises(ModelError, match=rf"{what} .*broken.toml is not valid TOML"):
        reader(bad)
    with pytest.raises(ModelError, match="not found"):
        reader(tmp_path / "missing.toml")
