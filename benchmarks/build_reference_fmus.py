"""Build the Modelica Reference FMUs for FMI 1.0 (CS, ME), 2.0 and 3.0 into the layout that
benchmarks/reference_fmus.py and tests/test_reference_fmus.py read (``COSIM_REFERENCE_FMUS``)::

    python benchmarks/build_reference_fmus.py OUT [--source SRC] [--head HEAD]

``SRC``: a checkout of github.com/modelica/Reference-FMUs at v0.0.39 (the last with FMI 1.0;
cloned into OUT/src when left out); ``HEAD``: a checkout of its main branch for the reference
CSVs (``<Model>/<Model>_out.csv``; cloned into OUT/head when left out). Writes
``OUT/fmi1-CS``, ``OUT/fmi1-ME``, ``OUT/fmi2``, ``OUT/fmi3`` (the ``*.fmu``) and
``OUT/refs/<Model>/``. Needs git, cmake and a C compiler; their code stays outside this
repository.
"""

from __future__ import annotations

import argparse
import shutil
import subprocess
from pathlib import Path

REPO = "https://github.com/modelica/Reference-FMUs"
BUILDS = {"fmi1-CS": ("1", "CS"), "fmi1-ME": ("1", "ME"), "fmi2": ("2", "ME"),
          "fmi3": ("3", "ME")}  # fmt: skip


def _clone(dest: Path, tag: str | None) -> Path:
    if not dest.is_dir():
        subprocess.run(["git", "clone", "--depth", "1", *(["--branch", tag] if tag else []),
                        REPO, str(dest)], check=True)  # fmt: skip
    return dest


def _patch(src: Path) -> None:
    """Build the FMUs only (not the examples), without -Werror (newer compilers warn)."""
    cml = src / "CMakeLists.txt"
    text = cml.read_text().replace("include(examples/Examples.cmake)",
                                   "# include(examples/Examples.cmake)")
    cml.write_text(text.replace(" -Werror)", ")"))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("out", type=Path)
    ap.add_argument("--source", type=Path)
    ap.add_argument("--head", type=Path)
    args = ap.parse_args()
    out = args.out.resolve()
    src = args.source or _clone(out / "src", "v0.0.39")
    head = args.head or _clone(out / "head", None)
    _patch(src)
    for name, (version, kind) in BUILDS.items():
        build = out / f"build-{name}"
        subprocess.run(["cmake", "-S", str(src), "-B", str(build), f"-DFMI_VERSION={version}",
                        f"-DFMI_TYPE={kind}", f"-DCMAKE_INSTALL_PREFIX={out / name}"],
                       check=True)  # fmt: skip
        subprocess.run(["cmake", "--build", str(build)], check=True)
        subprocess.run(["cmake", "--install", str(build)], check=True)
    for csv in head.glob("*/*_out.csv"):
        (out / "refs" / csv.parent.name).mkdir(parents=True, exist_ok=True)
        shutil.copy(csv, out / "refs" / csv.parent.name / csv.name)
    print(f"COSIM_REFERENCE_FMUS={out}")


if __name__ == "__main__":
    main()
