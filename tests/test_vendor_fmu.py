"""A vendor FMU with other variable names replaces ours through the hydraulics file alone."""

from __future__ import annotations

import re
import zipfile
from pathlib import Path

import numpy as np

from cosim.hydraulics.build import fmu_path
from cosim.mission import run_mission
from cosim.paths import load_toml

RENAME = {"u": "valve_cmd", "s": "x_piston", "s_dot": "v_piston", "F": "force",
          "k_h": "stiffness", "p_A0": "pA_start", "p_B0": "pB_start", "stroke": "Stroke"}


def _vendor_copy(dest: Path) -> Path:
    """Our HydraulicCylinder FMU with its variables renamed, as another vendor's would be."""
    src = fmu_path("HydraulicCylinder")
    out = dest / "VendorCylinder.fmu"
    with zipfile.ZipFile(src) as zin, zipfile.ZipFile(out, "w", zipfile.ZIP_DEFLATED) as zout:
        for item in zin.infolist():
            data = zin.read(item.filename)
            if item.filename == "modelDescription.xml":
                text = data.decode()
                for ours, theirs in RENAME.items():
                    text = re.sub(rf'name="{re.escape(ours)}"', f'name="{theirs}"', text)
                data = text.encode()
            zout.writestr(item, data)
    return out


def test_vendor_cylinder_swapped_in_by_configuration(tmp_path: Path) -> None:
    vendor = _vendor_copy(tmp_path)
    port_map = "{ " + ", ".join(f'{o} = "{t}"' for o, t in RENAME.items()) + " }"
    text = (Path(load_toml("hydraulics.toml")[1])).read_text()
    text = text.replace('[actuator.main]\nfmu = "HydraulicCylinder"',
                        f'[actuator.main]\nfmu = "{vendor}"\nport_map = {port_map}')
    assert str(vendor) in text
    swapped = tmp_path / "hydraulics_vendor.toml"
    swapped.write_text(text)
    common = {"simulation.stop_time": 2.0}
    ours = run_mission(out_dir=tmp_path / "ours", fidelity="cosim", plots=False,
                       overrides=common)
    theirs = run_mission(out_dir=tmp_path / "theirs", fidelity="cosim", plots=False,
                         overrides={**common, "machine.hydraulics": str(swapped)})
    comp = theirs.result.info["components"]["cyl_main"]
    assert "VendorCylinder" in str(comp)
    for sig in ("boom.q3", "cyl_main.p_A", "cyl_main.F"):
        a, b = ours.result.recorder[sig], theirs.result.recorder[sig]
        assert np.ptp(a) > 0 and np.array_equal(a, b), sig
