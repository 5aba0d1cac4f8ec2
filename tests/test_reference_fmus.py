"""The Modelica Reference FMUs (FMI 1.0 CS and ME, 2.0 and 3.0 both interfaces) against
their reference CSVs and independent solutions (benchmarks/reference_fmus.py), a fast subset.
Their code is not ours to ship: the test runs where they are built
(``python benchmarks/build_reference_fmus.py OUT`` clones and builds them, then names the
folder for ``COSIM_REFERENCE_FMUS``: ``fmi1-CS``, ``fmi1-ME``, ``fmi2``, ``fmi3`` with the
``*.fmu``, ``refs/<Model>/<Model>_out.csv``); it is skipped elsewhere. FMI 1.0 and Model
Exchange are tested everywhere with our own FMUs (test_fmu_fmi1.py, test_fmu_model_exchange.py)."""

from __future__ import annotations

import os
import sys
from pathlib import Path

import pytest

ROOT = Path(os.environ.get("COSIM_REFERENCE_FMUS", "/nonexistent"))
pytestmark = pytest.mark.skipif(not (ROOT / "fmi1-ME").is_dir(), reason=(
    "Reference FMUs not built: set COSIM_REFERENCE_FMUS (see benchmarks/reference_fmus.py)"))
sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "benchmarks"))


@pytest.mark.parametrize("build", ["fmi1-CS", "fmi1-ME", "fmi2", "fmi3"])
@pytest.mark.parametrize("model", ["Dahlquist", "BouncingBall", "Stair", "VanDerPol"])
def test_reference_fmu(build: str, model: str) -> None:
    from reference_fmus import _interfaces, run_one

    fmu = ROOT / build / f"{model}.fmu"
    for interface in _interfaces(fmu):
        row = run_one(fmu, ROOT / "refs", interface, isolate=False)
        assert row["status"] == "completed", row
        done, total = row["rows"].split("/")
        assert done == total, row  # Stair: its last step, at its request to end, recorded
        n_ok, n = map(int, row["match"].split("/"))
        if interface == "co-simulation":  # the CSVs are the co-simulation results
            assert n_ok == n and row["worst"] < 1e-6, row
        elif model == "Stair":  # time events: exact
            assert row["worst"] < 1e-9, row
        else:  # CVODE at 1e-6 against the exact solution or DOP853 at 1e-12
            assert row["exact"] < 2e-3, row
