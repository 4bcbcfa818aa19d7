"""Import layering: idvs.data sits before control and eval on the data path and imports neither."""

import subprocess
import sys
from pathlib import Path

import idvs


def test_data_imports_neither_control_nor_eval():
    pkgs = sorted(p.stem for p in (Path(idvs.__file__).parent / "data").glob("*.py") if p.stem != "__init__")
    code = ("import importlib, sys\n"
            f"for m in {pkgs!r}: importlib.import_module('idvs.data.' + m)\n"
            "bad = sorted(m for m in sys.modules if m.startswith(('idvs.control', 'idvs.eval')))\n"
            "print(','.join(bad))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout.strip()
    assert out == "", f"idvs.data pulls in {out}"


def test_idvs_never_imports_idvs_snn():
    """idvs reaches idvs_snn only by name (model / agent registries): importing all of idvs loads none of it."""
    root = Path(idvs.__file__).parent
    mods = sorted("idvs." + ".".join(p.relative_to(root).with_suffix("").parts) for p in root.rglob("*.py")
                  if p.stem != "__init__")
    code = ("import importlib, sys\n"
            f"for m in {mods!r}: importlib.import_module(m)\n"
            "print(','.join(sorted(m for m in sys.modules if m.startswith('idvs_snn'))))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout.strip()
    assert out == "", f"importing idvs pulls in {out}"
