"""The layers hold: basekit under everything, neuromod and robotsim apart, discretizer on top (its application
subpackage over its library); no import cycles.

Static checks walk every module with ast, lazy imports inside functions
included; the subprocess checks import each package's modules and run its
command line's ``--help`` (every subcommand's too) and look at what was loaded.
"""

import ast
import pathlib
import subprocess
import sys

import pytest
from tests.support import ROOT

PACKAGES = ("basekit", "neuromod", "robotsim", "discretizer")
# What each package may import from the others (discretizer is the application layer: all of them).
ALLOWED = {"basekit": set(), "neuromod": {"basekit"}, "robotsim": {"basekit"},
           "discretizer": {"basekit", "neuromod", "robotsim"}}


def _modules() -> dict[str, pathlib.Path]:
    mods = {}
    for pkg in PACKAGES:
        # Subpackages too (discretizer.localisation): a module's name is its dotted path.
        for path in sorted((ROOT / pkg).rglob("*.py")):
            parts = path.relative_to(ROOT).with_suffix("").parts
            mods[".".join(parts[:-1] if parts[-1] == "__init__" else parts)] = path
    return mods


def _imports(path: pathlib.Path, known: set[str]) -> set[str]:
    """First-party modules ``path`` imports anywhere (top level or inside functions)."""
    found = set()
    for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
        if isinstance(node, ast.Import):
            names = [a.name for a in node.names]
        elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            names = [f"{node.module}.{a.name}" if f"{node.module}.{a.name}" in known else node.module
                     for a in node.names]
        else:
            continue
        found.update(n for n in names if n.split(".")[0] in PACKAGES)
    return found


def _graph() -> dict[str, set[str]]:
    mods = _modules()
    return {name: _imports(path, set(mods)) & set(mods) for name, path in mods.items()}


def test_no_package_imports_a_layer_above_or_beside_it():
    mods = _modules()
    bad = []
    for name, path in mods.items():
        pkg = name.split(".")[0]
        for target in _imports(path, set(mods)):
            other = target.split(".")[0]
            if other != pkg and other not in ALLOWED[pkg]:
                bad.append(f"{name} imports {target}")
    assert bad == []


def test_the_bridges_library_never_imports_its_application_layer():
    # discretizer.app (command lines, experiment runs, tables, report, video, benches) composes the bridge's
    # library; the library (sensing, belief, primitives, localisation, environments, planner, fleets) stands alone.
    mods = _modules()
    bad = [f"{name} imports {target}" for name, path in mods.items()
           if name.startswith("discretizer") and not name.startswith("discretizer.app")
           and name != "discretizer.__main__"
           for target in _imports(path, set(mods)) if target.startswith("discretizer.app")]
    assert bad == []


# A module's name says what it holds, and one package or subpackage holds each name, so that ``video.py`` or
# ``controllers.py`` means one thing. The exceptions are conventions, each held by exactly the packages listed here.
PYTHONS_OWN = ("__init__.py", "__main__.py")
SHARED_NAMES = {
    "cli.py": (("discretizer/app", "neuromod", "robotsim"),
               "each package's own command line (python -m neuromod, robotsim, discretizer), on basekit.cli_kit"),
    "config.py": (("discretizer/localisation", "robotsim"),
                  "each package's own settings dataclass: the simulation's SimConfig, the localiser's MCLConfig"),
}


def _holders(files, name: str) -> list[str]:
    """The packages and subpackages among ``files`` (paths relative to the checkout) holding a module ``name``."""
    return sorted(str(pathlib.PurePath(f).parent) for f in files if pathlib.PurePath(f).name == name)


def _names_held_twice(files, shared: dict) -> list[str]:
    """Each module name two packages hold that ``shared`` does not list with exactly those holders, and each name
    ``shared`` lists with other holders than hold it (an allowance no longer true)."""
    names = {pathlib.PurePath(f).name for f in files} - set(PYTHONS_OWN)
    return [f"{name}: {', '.join(_holders(files, name))}" for name in sorted(names | set(shared))
            if (len(_holders(files, name)) > 1 or name in shared)
            and tuple(_holders(files, name)) != tuple(sorted(shared.get(name, ((), ""))[0]))]


def test_the_name_check_sees_a_name_held_twice():
    files = ["basekit/fleet.py", "robotsim/fleet.py", "discretizer/app/bench.py", "neuromod/bench_grn.py",
             "neuromod/cli.py", "robotsim/cli.py", "basekit/__init__.py", "robotsim/__init__.py"]
    shared = {"cli.py": (("neuromod", "robotsim"), "each package's command line")}
    assert _names_held_twice(files, shared) == ["fleet.py: basekit, robotsim"]
    assert _names_held_twice([*files, "basekit/cli.py"], shared) == ["cli.py: basekit, neuromod, robotsim",
                                                                      "fleet.py: basekit, robotsim"]
    assert _names_held_twice(files[2:], shared | {"bench.py": (("discretizer/app", "robotsim"), "")}) == [
        "bench.py: discretizer/app"]


def test_no_two_packages_hold_a_module_of_one_name_but_the_listed_conventions():
    files = [path.relative_to(ROOT).as_posix() for pkg in PACKAGES for path in (ROOT / pkg).rglob("*.py")]
    assert all(reason for _, reason in SHARED_NAMES.values())
    assert _names_held_twice(files, SHARED_NAMES) == []


def _cycles(graph: dict[str, set[str]]) -> list[set[str]]:
    """Strongly connected components with more than one module, or a module importing itself (Tarjan)."""
    index, low, stack, on_stack, out = {}, {}, [], set(), []

    def visit(v):
        index[v] = low[v] = len(index)
        stack.append(v)
        on_stack.add(v)
        for w in graph[v]:
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on_stack:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            comp = set()
            while True:
                w = stack.pop()
                on_stack.discard(w)
                comp.add(w)
                if w == v:
                    break
            if len(comp) > 1 or v in graph[v]:
                out.append(comp)

    for v in sorted(graph):
        if v not in index:
            visit(v)
    return out


def test_the_cycle_finder_finds_a_cycle():
    assert _cycles({"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": {"a"}}) == [{"a", "b", "c"}]
    assert _cycles({"a": {"b"}, "b": set()}) == []


def test_no_module_imports_another_that_imports_it_back():
    cycles = _cycles(_graph())
    assert cycles == []


_LOADED = ("import sys\n{body}\n"
           "bad = sorted(m for m in sys.modules if m.split('.')[0] in {forbidden!r})\n"
           "print(','.join(bad))\n")


def _loaded_modules(body: str, forbidden: tuple[str, ...]) -> str:
    code = _LOADED.format(body=body, forbidden=forbidden)
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd=ROOT, check=True)
    return out.stdout.strip()


def _help_everywhere(pkg: str) -> str:
    """Run ``python -m pkg --help`` and every subcommand's ``--help`` in this process."""
    return (f"import runpy\nfrom {pkg}.cli import build_parser\n"
            f"commands = list(build_parser()._subparsers._group_actions[0].choices)\n"
            f"for argv in [['--help']] + [[c, '--help'] for c in commands]:\n"
            f"    sys.argv = ['{pkg}', *argv]\n"
            f"    try:\n"
            f"        runpy.run_module('{pkg}', run_name='__main__', alter_sys=True)\n"
            f"    except SystemExit:\n"
            f"        pass\n")


@pytest.mark.parametrize("pkg", ["neuromod", "robotsim"])
def test_a_package_and_its_command_line_load_no_other_layer(pkg):
    others = tuple(p for p in ("neuromod", "robotsim", "discretizer") if p != pkg)
    mods = [m for m in _modules() if m.split(".")[0] == pkg and m not in (pkg, f"{pkg}.__main__")]
    assert _loaded_modules("".join(f"import {m}\n" for m in mods), others) == ""
    assert _loaded_modules("import io, contextlib\nwith contextlib.redirect_stdout(io.StringIO()):\n" +
                           "".join("    " + line + "\n" for line in _help_everywhere(pkg).splitlines()),
                           others) == ""


def test_basekit_loads_none_of_the_packages():
    mods = [m for m in _modules() if m.split(".")[0] == "basekit"]
    assert _loaded_modules("".join(f"import {m}\n" for m in mods), ("neuromod", "robotsim", "discretizer")) == ""


def test_the_hardware_seam_imports_no_simulator():
    # A real robot's driver implements robotsim.interface without pymunk, numba or OpenCV installed.
    body = "import robotsim.interface\n"
    assert _loaded_modules(body, ("pymunk", "numba", "cv2")) == ""
    code = (f"import sys\n{body}print(','.join(m for m in sys.modules if m.startswith('robotsim.') "
            "and m != 'robotsim.interface'))\n")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd=ROOT, check=True)
    assert out.stdout.strip() == ""
