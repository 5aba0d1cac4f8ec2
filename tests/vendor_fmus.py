"""Build the test FMUs of tests/data/ (hand-written C, third-party conventions) into a folder."""

from __future__ import annotations

import subprocess
import zipfile
from pathlib import Path

import fmpy

from cosim.hydraulics.build import _fmi_headers, c_compiler

DATA = Path(__file__).parent / "data"


def build_test_fmu(name: str, dest: Path, source_dir: str | None = None) -> Path:
    """``dest/<name>.fmu`` from ``tests/data/<source_dir>/`` (its C files, its
    modelDescription.xml, FMI 2 or 3, and its resources/; the binary named after the model
    identifier ``name``)."""
    src = DATA / (source_dir or name.lower())
    fmi3 = 'fmiVersion="3.0"' in (src / "modelDescription.xml").read_text()
    platform = fmpy.platform_tuple if fmi3 else fmpy.platform
    lib = f"binaries/{platform}/{name}{fmpy.sharedLibraryExtension}"
    so = dest / f"{name}_build" / lib
    so.parent.mkdir(parents=True, exist_ok=True)
    cmd = [*c_compiler(), "-shared", "-fPIC", "-O2", "-std=c99", "-D_DEFAULT_SOURCE",
           "-Wall", f"-I{_fmi_headers()}", *map(str, sorted(src.glob("*.c"))), "-o", str(so),
           "-lm"]  # fmt: skip
    subprocess.run(cmd, check=True, capture_output=True, text=True)
    out = dest / f"{name}.fmu"
    with zipfile.ZipFile(out, "w", zipfile.ZIP_DEFLATED) as zf:
        zf.write(src / "modelDescription.xml", "modelDescription.xml")
        zf.write(so, lib)
        for c in sorted(src.glob("*.c")):
            zf.write(c, f"sources/{c.name}")
        for r in sorted((src / "resources").glob("*")):
            zf.write(r, f"resources/{r.name}")
    return out
