"""Property-based TOML round trips of the model files, hypothesis:

- every ranged scenario value (``cosim.schema.scenario.RANGES``): ``--set key=value`` as
  the command line parses it gives the same scenario as the file written with that value
  (tomli-w, a second TOML implementation), and a value out of its range is refused the
  same way on both paths, naming the key;
- a tree stand (stems apart) written as TOML and as CSV loads to the same trees, and
  each tree's axis passes through its base and leans by its lean.

Floats are written by ``repr`` (CSV) and tomli-w (TOML): both round-trip exactly, so the
comparisons are exact.
"""

from __future__ import annotations

import csv
import math
import tempfile
from pathlib import Path

import numpy as np
import pytest

hypothesis = pytest.importorskip("hypothesis")
tomli_w = pytest.importorskip("tomli_w")
from hypothesis import given, settings  # noqa: E402
from hypothesis import strategies as st  # noqa: E402

from cosim.commands.values import set_overrides  # noqa: E402
from cosim.errors import ModelError  # noqa: E402
from cosim.mission.scenario import load_scenario  # noqa: E402
from cosim.schema.scenario import RANGES  # noqa: E402
from cosim.schema.stand import overlaps  # noqa: E402
from cosim.sensing.stand import load_stand  # noqa: E402

SETTINGS = settings(max_examples=40, deadline=None, derandomize=True, database=None)
BASE = load_scenario("mission.toml")
# the macro step and the control period must divide each other: not a free range
FREE = sorted(k for k in RANGES if k not in ("control.dt", "simulation.step")
              and k.partition(".")[0] in BASE.data)  # fmt: skip


def _literal(value: object) -> str:
    """``value`` as a TOML literal, by tomli-w."""
    return tomli_w.dumps({"v": value}).partition("=")[2].strip()


def _from_file(key: str, value: object):
    """mission.toml written (tomli-w) with ``key`` set to ``value`` and loaded again (its
    included files keep their names: they resolve in the package's models)."""
    data = {k: (dict(v) if isinstance(v, dict) else v) for k, v in BASE.data.items()}
    table, _, name = key.partition(".")
    data[table][name] = value
    with tempfile.TemporaryDirectory(prefix="cosim-toml-") as folder:
        path = Path(folder) / "mission.toml"
        path.write_text(tomli_w.dumps(data))
        return load_scenario(path)


@st.composite
def in_range(draw) -> tuple[str, float]:
    key = draw(st.sampled_from(FREE))
    lo, hi, _ = RANGES[key]
    value = draw(st.floats(max(lo, 0.0), hi, exclude_min=True, allow_nan=False))
    return key, value


@SETTINGS
@given(in_range())
def test_set_on_the_command_line_equals_editing_the_file(kv) -> None:
    key, value = kv
    overrides = set_overrides([f"{key}={_literal(value)}"])
    assert overrides == {key: value} and type(overrides[key]) is float
    by_set = BASE.with_overrides(overrides)
    by_file = _from_file(key, value)
    assert by_file.data == by_set.data
    table, _, name = key.partition(".")
    assert by_set.data[table][name] == value


@st.composite
def out_of_range(draw) -> tuple[str, float]:
    key = draw(st.sampled_from(FREE))
    lo, hi, _ = RANGES[key]
    below = st.floats(max_value=lo, allow_nan=False, allow_infinity=False)
    above = st.floats(min_value=hi, exclude_min=True, allow_nan=False, allow_infinity=False)
    return key, draw(st.one_of(below, above) if lo >= 0 else above)


@SETTINGS
@given(out_of_range())
def test_a_value_out_of_range_is_refused_from_the_command_line_and_from_the_file(kv) -> None:
    key, value = kv
    with pytest.raises(ModelError, match=f"--set {key}=.*out of range; valid: .*{key}"):
        BASE.with_overrides(set_overrides([f"{key}={_literal(value)}"]))
    with pytest.raises(ModelError, match=f"{key} = .*out of range; valid: .*{key}"):
        _from_file(key, value)


names = st.text("abcdefghijklmnopqrstuvwxyz0123456789_", min_size=1, max_size=8)


@st.composite
def _any_stands(draw) -> list[dict]:
    n = draw(st.integers(1, 6))
    tree_names = draw(st.lists(names, min_size=n, max_size=n, unique=True))
    return [{"name": nm, "species": draw(st.sampled_from(["aspen", "birch", "pine"])),
             "x": draw(st.floats(-20, 20)), "y": draw(st.floats(-20, 20)),
             "dbh": draw(st.floats(0.03, 1.5)), "height": draw(st.floats(1.0, 50.0)),
             "lean": draw(st.floats(0.0, 0.5)), "lean_azimuth": draw(st.floats(-math.pi, math.pi))}
            for nm in tree_names]  # fmt: skip


#: trees whose stems do not overlap (an overlapping stand is bad input)
stands = lambda: _any_stands().filter(lambda trees: not overlaps(trees))  # noqa: E731


@SETTINGS
@given(stands())
def test_stand_as_toml_and_as_csv_loads_the_same_trees(trees) -> None:
    with tempfile.TemporaryDirectory(prefix="cosim-stand-") as tmp:
        a, b = _stand_both_ways(Path(tmp), trees)
    assert a.trees == b.trees
    for rec, tree in zip(trees, a.trees, strict=True):
        assert (tree.name, tree.x, tree.y, tree.dbh, tree.lean) == (rec["name"], rec["x"],
                                                                    rec["y"], rec["dbh"],
                                                                    rec["lean"])  # fmt: skip
        np.testing.assert_allclose(tree.point_at_height(0.0), [rec["x"], rec["y"], 0.0],
                                   atol=1e-12)  # fmt: skip
        assert float(np.linalg.norm(tree.axis)) == pytest.approx(1.0, rel=1e-12)
        assert math.acos(tree.axis[2]) == pytest.approx(rec["lean"], abs=1e-7)


def _stand_both_ways(folder: Path, trees: list[dict]) -> tuple:
    (folder / "s.toml").write_text(tomli_w.dumps({"ground_z": 0.0, "tree": trees}))
    with (folder / "s.csv").open("w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=list(trees[0]))
        w.writeheader()
        w.writerows({k: (repr(v) if isinstance(v, float) else v) for k, v in t.items()}
                    for t in trees)  # fmt: skip
    return load_stand(folder / "s.toml"), load_stand(folder / "s.csv")
