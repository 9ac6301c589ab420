"""The package's layout: no two modules import each other (directly or round a longer loop, counting the
imports inside functions), every module says its job in its docstring, and no module grows past the size
one job needs."""
import ast
from pathlib import Path

PACKAGE = Path(__file__).resolve().parents[1] / "sphstudy"

#: the longest module allowed, in lines; the compiled pair loop (solver/numba/step.py) is the one module near it
MAX_LINES = 450


def modules() -> dict[str, Path]:
    out = {}
    for path in PACKAGE.rglob("*.py"):
        parts = path.relative_to(PACKAGE.parent).with_suffix("").parts
        name = ".".join(parts[:-1] if parts[-1] == "__init__" else parts)
        out[name] = path
    return out


def imported(name: str, path: Path, known: dict) -> set[str]:
    """The package's modules that ``name`` imports anywhere in its text (``from . import x`` imports x)."""
    package = name if path.name == "__init__.py" else name.rpartition(".")[0]
    found = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.Import):
            found.update(a.name for a in node.names if a.name in known)
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = package.split(".")
                base = base[: len(base) - (node.level - 1)]
                target = ".".join(base + ([node.module] if node.module else []))
            else:
                target = node.module or ""
            subs = [f"{target}.{a.name}" for a in node.names if f"{target}.{a.name}" in known]
            if subs and not node.module:
                found.update(subs)  # from . import a, b: the modules a and b, not the package
            elif target in known:
                found.add(target)
                found.update(subs)
    return found - {name}


def test_no_import_cycle():
    known = modules()
    graph = {name: imported(name, path, known) for name, path in known.items()}
    # a package's __init__ re-exporting its own modules is not a cycle of jobs: leave packages out
    packages = {n for n, p in known.items() if p.name == "__init__.py"}
    graph = {n: {d for d in deps if d not in packages} for n, deps in graph.items() if n not in packages}
    state, cycles = {}, []

    def visit(node, stack):
        state[node] = "open"
        for dep in sorted(graph.get(node, ())):
            if state.get(dep) == "open":
                cycles.append(stack[stack.index(dep):] + [dep])
            elif dep not in state:
                visit(dep, stack + [dep])
        state[node] = "done"

    for name in sorted(graph):
        if name not in state:
            visit(name, [name])
    assert not cycles, cycles


def test_every_module_says_its_job_and_stays_small():
    for name, path in modules().items():
        text = path.read_text()
        doc = ast.get_docstring(ast.parse(text))
        assert doc and len(doc.split()) >= 5, f"{name} has no docstring saying its job"
        assert len(text.splitlines()) <= MAX_LINES, f"{name} has {len(text.splitlines())} lines"


def test_the_engine_does_not_import_the_config_layer():
    """The solver is handed its settings (sphstudy.solver.settings.SolverSettings); it reads no run config."""
    known = modules()
    for name, path in known.items():
        if name.startswith("sphstudy.solver"):
            assert "sphstudy.config" not in imported(name, path, known), name


def test_the_physics_is_written_once_beside_the_engines():
    """The engines (solver/numba/, solver/cuda/) compile the physics of solver/'s modules; those modules import
    neither engine, except the backend interface, which picks one."""
    known = modules()
    engines = ("sphstudy.solver.numba", "sphstudy.solver.cuda")
    for name, path in known.items():
        if name.count(".") == 2 and name.startswith("sphstudy.solver.") and name != "sphstudy.solver.backend":
            if name in engines:
                continue
            assert not {d for d in imported(name, path, known) if d.startswith(engines)}, name
    for name in (n for n in known if n.startswith("sphstudy.solver.cuda.")):  # nor does one engine the other
        assert not {d for d in imported(name, known[name], known) if d.startswith("sphstudy.solver.numba")}, name
