"""A system of FMI 1.0 co-simulation FMUs from an SSP file written by hand as another tool
would (tests/data/ssp_chain: three chained DecayCS FMUs, inline parameter values, a ``.ssv``
parameter set, a linear transformation) run side by side with libcosim (libcosimpy) on the
same files, both fixed-step Jacobi; and our SSP export of it read back by libcosim."""

from __future__ import annotations

import shutil
from pathlib import Path

import numpy as np
import pytest
from vendor_fmus import DATA, build_test_fmu

from cosim.master.algorithm import MasterOptions
from cosim.master.recorder import simulate
from cosim.master.ssp import export_ssp, import_ssp

libcosim = pytest.importorskip("libcosimpy.CosimExecution", reason="libcosimpy not installed")
H, N = 0.1, 10  # s, steps


@pytest.fixture(scope="module")
def chain(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """The SSP folder with the FMU built into its resources."""
    root = tmp_path_factory.mktemp("ssp")
    shutil.copytree(DATA / "ssp_chain", root / "chain")
    fmu = build_test_fmu("DecayCS", root / "build", "decay_fmi1_cs")
    shutil.copy(fmu, root / "chain" / "resources" / "DecayCS.fmu")
    return root / "chain"


def _libcosim(ssp: Path) -> np.ndarray:
    """x of a, b, c after each of N steps of H in libcosim."""
    from libcosimpy.CosimLogging import CosimLogLevel, log_output_level
    from libcosimpy.CosimObserver import CosimObserver

    log_output_level(CosimLogLevel.ERROR)
    ex = libcosim.CosimExecution.from_ssp_file(str(ssp), step_size=int(round(H * 1e9)))
    index = {s.name.decode(): s.index for s in ex.slave_infos()}
    obs = CosimObserver.create_last_value()
    ex.add_observer(obs)
    rows = []
    for _ in range(N):
        ex.step()
        rows.append([obs.last_real_values(index[n], [0])[0] for n in "abc"])
    return np.array(rows)


def _ours(ssd: Path) -> np.ndarray:
    system, run = import_ssp(ssd)
    assert run["simulation"] == {"start_time": 0.0, "stop_time": 1.0}
    res = simulate(system, MasterOptions(step=H, algorithm="jacobi"), N * H)
    return np.array([res.recorder[f"{n}.x"][1:] for n in "abc"]).T


def test_fmi1_ssp_system_equals_libcosim(chain: Path) -> None:
    ours, theirs = _ours(chain / "SystemStructure.ssd"), _libcosim(chain)
    t = H * np.arange(1, N + 1)
    assert np.max(np.abs(ours[:, 0] - np.exp(-2.0 * t))) < 1e-12  # a: k = 2 (inline values)
    assert ours[-1, 2] != pytest.approx(ours[-1, 1])  # c: the .ssv and the transformation act
    assert np.max(np.abs(ours - theirs) / np.abs(theirs)) < 1e-6


def test_our_export_read_back_by_libcosim(chain: Path, tmp_path: Path) -> None:
    system, _ = import_ssp(chain / "SystemStructure.ssd")
    out = tmp_path / "exported.ssp"
    assert export_ssp(system, out, stop_time=1.0) == []
    assert np.max(np.abs(_libcosim(out) - _libcosim(chain)) / np.abs(_libcosim(chain))) < 1e-12
