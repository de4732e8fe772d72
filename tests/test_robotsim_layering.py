"""robotsim imports nothing from neuromod or discretizer (only the CLI composition root may)."""

import ast
import pathlib
import subprocess
import sys

PKG = pathlib.Path(__file__).resolve().parents[1] / "robotsim"
COMPOSITION_ROOTS = {"cli.py", "__main__.py"}


def test_no_module_imports_the_other_layers():
    for path in sorted(PKG.glob("*.py")):
        if path.name in COMPOSITION_ROOTS:
            continue
        tree = ast.parse(path.read_text())
        for node in ast.walk(tree):
            names = []
            if isinstance(node, ast.Import):
                names = [a.name for a in node.names]
            elif isinstance(node, ast.ImportFrom) and node.module:
                names = [node.module]
            for name in names:
                assert name.split(".")[0] not in {"neuromod", "discretizer"}, (path.name, name)


def test_importing_the_library_loads_no_other_layer():
    mods = [f"robotsim.{p.stem}" for p in sorted(PKG.glob("*.py")) if p.name not in COMPOSITION_ROOTS | {"__init__.py"}]
    code = ("import sys\n" + "".join(f"import {m}\n" for m in mods) +
            "bad = sorted(m for m in sys.modules if m.split('.')[0] in ('neuromod', 'discretizer'))\n"
            "print(','.join(bad))\n")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == ""


def test_the_hardware_seam_imports_no_simulator():
    # A real robot's driver implements robotsim.interface without pymunk, numba or OpenCV installed.
    code = ("import sys\nimport robotsim.interface\n"
            "bad = sorted(m for m in sys.modules if m.split('.')[0] in ('pymunk', 'numba', 'cv2', 'robotsim.sim'))\n"
            "bad += [m for m in sys.modules if m.startswith('robotsim.') and m != 'robotsim.interface']\n"
            "print(','.join(bad))\n")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == ""
