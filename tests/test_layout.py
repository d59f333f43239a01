"""The layering rules of docs/architecture.md: no import cycle among the project's
modules (imports inside functions count too), and nothing outside lm_envs imports an
underscore module of it."""
import ast
import os

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
PACKAGES = ("lm_envs", "baselines", "agents")


def _modules() -> dict[str, str]:
    out = {}
    for pkg in PACKAGES:
        for dirpath, _, files in os.walk(os.path.join(ROOT, pkg)):
            for f in files:
                if f.endswith(".py"):
                    path = os.path.join(dirpath, f)
                    name = os.path.relpath(path, ROOT)[:-3].replace(os.sep, ".")
                    out[name[:-9] if name.endswith(".__init__") else name] = path
    return out


def _imports(path: str, mods: dict[str, str]) -> set[str]:
    found = set()
    for node in ast.walk(ast.parse(open(path, encoding="utf-8").read())):
        if isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            for alias in node.names:
                full = f"{node.module}.{alias.name}"
                found.add(full if full in mods else node.module)
        elif isinstance(node, ast.Import):
            found |= {a.name for a in node.names}
    return {m for m in found if m in mods}


def test_no_import_cycles():
    mods = _modules()
    graph = {m: _imports(p, mods) - {m} for m, p in mods.items()}
    for m in graph:               # a package's __init__ re-exports: importing it is not a cycle edge back
        graph[m] = {t for t in graph[m] if not (t in PACKAGES and m.startswith(t + "."))}
    index, low, stack, on, cycles, counter = {}, {}, [], set(), [], [0]

    def visit(v):
        index[v] = low[v] = counter[0]
        counter[0] += 1
        stack.append(v)
        on.add(v)
        for w in graph[v]:
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            comp = []
            while True:
                w = stack.pop()
                on.discard(w)
                comp.append(w)
                if w == v:
                    break
            if len(comp) > 1:
                cycles.append(sorted(comp))

    for v in sorted(graph):
        if v not in index:
            visit(v)
    assert not cycles, cycles


def test_nothing_outside_lm_envs_imports_its_private_modules():
    mods = _modules()
    bad = [(m, t) for m, p in mods.items() if not m.startswith("lm_envs")
           for t in _imports(p, mods) if t.startswith("lm_envs.") and any(part.startswith("_") for part in t.split(".")[1:])]
    assert not bad, bad


def test_a_change_in_any_source_of_the_compiled_step_clears_the_numba_cache(tmp_path):
    """numba stamps a cached function with its own file only; lm_envs._jit keeps one
    digest of every source the compiled step is built from and clears lm_envs' cached
    functions when it differs (and only theirs)."""
    from lm_envs import _jit

    ours, other = tmp_path / "_kernel.step_batch-512.py311.nbi", tmp_path / "mypkg.f-3.py311.nbi"
    for f in (ours, other):
        f.write_text("x")
    _jit._clear_stale(str(tmp_path))
    assert not ours.exists() and other.exists() and (tmp_path / _jit._STAMP).exists()
    ours.write_text("x")                        # compiled again from the same sources: kept
    _jit._clear_stale(str(tmp_path))
    assert ours.exists()
    (tmp_path / _jit._STAMP).write_text("an older digest")
    _jit._clear_stale(str(tmp_path))
    assert not ours.exists() and other.exists()
