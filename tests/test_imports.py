"""The package's imports follow the data flow: no cycles, no arrow against the flow, and no
function-level import of motorcap's own modules (heavy third-party libraries, and motorcap's own
numba-compiled modules, may be imported where they are used, so that ``import motorcap``,
``motorcap --help`` and the commands on one configuration stay fast).

The flow, lowest first (a module may import from its own layer or the ones before it):
"""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

import motorcap

ROOT = Path(motorcap.__file__).parent
LAYERS = (
    ("exceptions", "units"),
    ("arrays", "geometry", "_io", "labelled", "tables", "distributed", "statistics", "roots"),
    ("dynamics",),
    ("robots",),
    ("control",),
    ("constraint",),
    ("task",),
    ("trials",),
    ("capability",),
    ("montecarlo",),
    ("human",),
    ("compare",),
    ("experiment",),
    ("study",),
    ("report",),
    ("cli",),
)
LAYER = {name: i for i, names in enumerate(LAYERS) for name in names}
# imported inside the functions that use them: optional extras, or heavy (>= 0.1 s) at import
LAZY = {"matplotlib", "xarray", "distributed", "dask", "scipy", "pandas", "tqdm", "pinocchio", "tomllib",
        "example_robot_data", "pybullet_data", "importlib", "signal", "resource", "rosbags", "mujoco", "numba",
        "concurrent",  # concurrent.futures imports logging: 0.01 s before any thread runs
        "multiprocessing", "ctypes"}  # 0.03 s: only where a worker process is forked, and in it
# motorcap's own numba-compiled modules: importing one imports numba (0.15 s) and loads its compiled
# code (0.5 s), so the code that runs them imports them where it runs them, and the commands on one
# configuration never do
LAZY_OWN = {"motorcap.trials._servo_kernel", "motorcap.trials.warmup",
            "motorcap.dynamics._small", "motorcap.dynamics.prepared",
            # a study's spec and set-up: imported by the CLI's early start for a study only (numpy, the
            # robots), so that ``--help`` and the other commands never load them there
            "motorcap.study.spec", "motorcap.study.setup"}
# what ``motorcap --help`` loads (the parser and the dispatcher) imports numpy, and motorcap's modules
# that import it, only where a value is parsed or a cache cleared: --help never needs numpy (0.15 s)
NUMPY_FREE = {"motorcap.cli.options", "motorcap.cli.caches"}


def _modules() -> dict[str, Path]:
    out = {}
    for path in sorted(ROOT.rglob("*.py")):
        rel = path.relative_to(ROOT).with_suffix("")
        parts = ["motorcap", *rel.parts]
        if parts[-1] == "__init__":
            parts = parts[:-1]
        out[".".join(parts)] = path
    return out


MODULES = _modules()


def _resolve(node: ast.ImportFrom, module: str, is_package: bool) -> str:
    if node.level == 0:
        return node.module or ""
    base = module.split(".")[: len(module.split(".")) - node.level + (1 if is_package else 0)]
    return ".".join(base + ([node.module] if node.module else []))


def _imports(module: str) -> list[tuple[str, int, bool, bool]]:
    """(imported module, line, at module level, only for type checking) of ``module``."""
    path = MODULES[module]
    tree = ast.parse(path.read_text())
    found = []

    def visit(node: ast.AST, top: bool, typing_only: bool) -> None:
        for child in ast.iter_child_nodes(node):
            if isinstance(child, ast.If) and "TYPE_CHECKING" in ast.unparse(child.test):
                visit(child, top, True)
                continue
            inner = top and not isinstance(child, ast.FunctionDef | ast.AsyncFunctionDef | ast.Lambda)
            if isinstance(child, ast.Import):
                found.extend((a.name, child.lineno, top, typing_only) for a in child.names)
            elif isinstance(child, ast.ImportFrom):
                target = _resolve(child, module, path.name == "__init__.py")
                for a in child.names:  # `from motorcap.x import y` may import the module motorcap.x.y
                    sub = f"{target}.{a.name}"
                    found.append((sub if sub in MODULES else target, child.lineno, top, typing_only))
            visit(child, inner, typing_only)

    visit(tree, True, False)
    return found


def _layer(module: str) -> int | None:
    parts = module.split(".")
    if parts[0] != "motorcap" or len(parts) == 1:
        return None
    return LAYER.get(parts[1])


def test_every_module_has_a_layer():
    missing = [m for m in MODULES if m != "motorcap" and _layer(m) is None]
    assert not missing, f"add these to LAYERS: {missing}"


def test_no_import_against_the_flow():
    bad = []
    for module in MODULES:
        if module == "motorcap":
            continue
        for target, line, _, _ in _imports(module):
            if target.startswith("motorcap.") and _layer(target) is not None and _layer(target) > _layer(module):
                bad.append(f"{module}:{line} imports {target}")
    assert not bad, "\n".join(bad)


def test_no_function_level_imports():
    bad = []
    for module in MODULES:
        if module == "motorcap":  # the lazy facade (PEP 562) is the one place that imports on demand
            continue
        for target, line, top, _ in _imports(module):
            if module in NUMPY_FREE and (target == "numpy" or target.startswith("motorcap.")):
                continue
            if not top and target not in LAZY_OWN and (target.startswith("motorcap")
                                                       or target.split(".")[0] not in LAZY):
                bad.append(f"{module}:{line} imports {target} inside a function")
    assert not bad, "\n".join(bad)


def test_no_import_cycles():
    graph = {m: {t for t, _, _, _ in _imports(m) if t in MODULES and t != m and t != "motorcap"}
             for m in MODULES if m != "motorcap"}
    for m in graph:  # a package's __init__ re-exports its modules: count edges to them, not from them
        graph[m] = {t for t in graph[m] if not (m.startswith(t + ".") and MODULES[t].name == "__init__.py")}
    state: dict[str, int] = {}
    cycles: list[list[str]] = []

    def walk(m: str, stack: list[str]) -> None:
        state[m] = 1
        for t in sorted(graph.get(m, ())):
            if state.get(t) == 1:
                cycles.append([*stack[stack.index(t):], t] if t in stack else [m, t])
            elif t not in state:
                walk(t, [*stack, t])
        state[m] = 2

    for m in sorted(graph):
        if m not in state:
            walk(m, [m])
    assert not cycles, "\n".join(" -> ".join(c) for c in cycles)


@pytest.mark.parametrize("name", ["motorcap.robots.model", "motorcap.dynamics.rigid_body"])
def test_the_walker_sees_imports(name):
    """The checks above would pass vacuously if the walker found nothing."""
    assert any(t.startswith("motorcap.") for t, _, _, _ in _imports(name))


@pytest.mark.parametrize("module", ["motorcap", "motorcap.cli.run", "--help"])
def test_start_up_loads_no_numerical_code(module):
    """``import motorcap``, the CLI's dispatcher and ``motorcap --help`` itself (which builds every
    parser) import no compiler or heavy library, not even numpy: each costs a tenth of a second or more."""
    import subprocess
    import sys

    load = "from motorcap.cli.run import main; main(['--help'])" if module == "--help" else f"import {module}"
    code = (f"import sys; {load}; heavy = {{'numpy', 'numba', 'llvmlite', 'scipy', 'pandas', 'matplotlib', "
            "'xarray'}; print(sorted(heavy & {m.split('.')[0] for m in sys.modules}))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    assert out.strip().splitlines()[-1] == "[]"


ONE_CONFIGURATION = {"info": ["info", "puma560"], "pip": ["pip", "puma560", "--q", "qg", "--qdot0=0,-0.3,0.5,0,-0.2,0"],
                     "fitts": ["fitts"],
                     "trials": ["trials", "puma560", "--out", "{dir}/t.csv"], "fit": ["fit", "{dir}/t.csv"],
                     "feasibility": ["feasibility", "puma560"], "compare": ["compare", "puma560", "ur5"]}


@pytest.fixture(scope="module")
def trials_file(tmp_path_factory):
    from motorcap.cli.run import main

    folder = tmp_path_factory.mktemp("one")
    assert main(["trials", "puma560", "--out", str(folder / "t.csv")]) == 0
    return folder


@pytest.mark.parametrize("command", sorted(ONE_CONFIGURATION))
def test_commands_on_one_configuration_load_no_heavy_library(command, trials_file, tmp_path):
    """The commands on one configuration compute with numpy and motorcap's tables: pandas (0.3 s to
    import), scipy, matplotlib and numba never load, and those without a robot not even llvmlite
    (the others link their cached dynamics kernels with it)."""
    import subprocess
    import sys

    argv = [a.replace("{dir}", str(trials_file if command == "fit" else tmp_path)) for a in ONE_CONFIGURATION[command]]
    robotless = ", 'llvmlite'" if command in ("fit", "fitts") else ""
    code = (f"import sys; from motorcap.cli.run import main; code = main({argv!r}); "
            f"heavy = {{'numba', 'scipy', 'pandas', 'matplotlib', 'xarray', 'pinocchio'{robotless}}}; "
            "print(code, sorted(heavy & {m.split('.')[0] for m in sys.modules}))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    assert out.strip().splitlines()[-1] == "0 []"
