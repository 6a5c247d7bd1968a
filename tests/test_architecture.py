"""The layers of docs/architecture.md, checked on the source itself.

Every module of ``netsim`` and ``dpc`` is parsed (AST, nothing imported) and
every import statement resolved to the module it names. Then:

- a module imports only its own layer or lower ones (type-checking-only
  imports included: a type hint naming a higher layer is a leak too);
- netsim never imports dpc;
- no two modules import each other at run time, directly or around a longer
  cycle (function-local imports count; ``if TYPE_CHECKING:`` ones do not);
- every package says in its docstring what it owns and what it may import;
- a module longer than ``LONG_LINES`` says in its docstring why it is long.
"""
from __future__ import annotations

import ast
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]

#: Layer of each package (and of the façade ``netsim/__init__.py``), lowest
#: first; a module belongs to the longest prefix listed.
LAYERS: dict[str, int] = {
    "netsim.errors": 0,
    "netsim.core": 1,
    "netsim.networks": 2,
    "netsim.plants": 3,
    "netsim.blocks": 4,
    "netsim": 5,               # the public façade re-exports core .. blocks
    "netsim.logs": 6,
    "netsim.views": 7,
    "netsim.experiments": 8,
    "netsim.sweeps": 9,
    "netsim.examples": 10,
    "netsim.cli": 11,
    "netsim.__main__": 11,    # python -m netsim: the command
    "dpc.mpc": 20,
    "dpc.casestudy": 21,
    "dpc.plugin": 22,
    "dpc": 23,
}

LONG_LINES = 400
WHY_LONG = "Why this module is long:"


def module_name(path: Path) -> str:
    rel = path.relative_to(ROOT).with_suffix("")
    parts = list(rel.parts)
    if parts[-1] == "__init__":
        parts.pop()
    return ".".join(parts)


def modules() -> dict[str, Path]:
    out = {}
    for top in ("netsim", "dpc"):
        for path in sorted((ROOT / top).rglob("*.py")):
            out[module_name(path)] = path
    return out


MODULES = modules()


def layer_of(module: str) -> int:
    best = None
    for prefix in LAYERS:
        if module == prefix or module.startswith(prefix + "."):
            if best is None or len(prefix) > len(best):
                best = prefix
    if best is None:
        raise AssertionError(f"{module} is in no layer of LAYERS: add it to the map")
    return LAYERS[best]


def _type_checking_lines(tree: ast.AST) -> set[int]:
    """Line numbers of statements inside ``if TYPE_CHECKING:`` blocks."""
    lines: set[int] = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.If) and (
                (isinstance(node.test, ast.Name) and node.test.id == "TYPE_CHECKING")
                or (isinstance(node.test, ast.Attribute) and node.test.attr == "TYPE_CHECKING")):
            for stmt in node.body:
                for sub in ast.walk(stmt):
                    if hasattr(sub, "lineno"):
                        lines.add(sub.lineno)
    return lines


def imports_of(name: str, path: Path) -> list[tuple[str, bool, int]]:
    """(imported module, at run time?, line) of every import of ``name``'s own
    packages (netsim, dpc); ``from pkg import mod`` names the submodule."""
    tree = ast.parse(path.read_text(), str(path))
    typing_only = _type_checking_lines(tree)
    is_package = path.name == "__init__.py"
    out = []
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            targets = [a.name for a in node.names]
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = name.split(".") if is_package else name.split(".")[:-1]
                base = base[:len(base) - node.level + 1]
                prefix = ".".join(base + ([node.module] if node.module else []))
            else:
                prefix = node.module or ""
            targets = []
            for alias in node.names:
                sub = f"{prefix}.{alias.name}"
                targets.append(sub if sub in MODULES else prefix)
        else:
            continue
        for target in targets:
            if target.split(".")[0] in ("netsim", "dpc"):
                out.append((target, node.lineno not in typing_only, node.lineno))
    return out


GRAPH = {name: imports_of(name, path) for name, path in MODULES.items()}


def test_the_walk_sees_the_whole_tree():
    # a test that could pass on an empty walk proves nothing: count what it checked
    n_modules = len(MODULES)
    n_imports = sum(len(v) for v in GRAPH.values())
    assert n_modules >= 60, n_modules
    assert n_imports >= 200, n_imports
    assert all(layer_of(m) is not None for m in MODULES)


def test_imports_only_go_downward():
    bad = []
    for name, edges in GRAPH.items():
        for target, _run_time, line in edges:
            if target not in MODULES:
                bad.append(f"{MODULES[name].relative_to(ROOT)}:{line}: unknown module {target}")
            elif layer_of(target) > layer_of(name):
                bad.append(f"{MODULES[name].relative_to(ROOT)}:{line}: {name} (layer "
                           f"{layer_of(name)}) imports {target} (layer {layer_of(target)})")
    assert not bad, "\n".join(bad)


def test_netsim_never_imports_dpc():
    bad = [f"{MODULES[name].relative_to(ROOT)}:{line}: imports {target}"
           for name, edges in GRAPH.items() if name.split(".")[0] == "netsim"
           for target, _rt, line in edges if target.split(".")[0] == "dpc"]
    assert not bad, "\n".join(bad)


def _cycles(edges: dict[str, set[str]]) -> list[list[str]]:
    """Strongly connected components with more than one module (Tarjan)."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on: set[str] = set()
    out: list[list[str]] = []
    counter = [0]

    def visit(v: str) -> None:
        index[v] = low[v] = counter[0]
        counter[0] += 1
        stack.append(v)
        on.add(v)
        for w in edges.get(v, ()):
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
                out.append(sorted(comp))

    for v in sorted(edges):
        if v not in index:
            visit(v)
    return out


def run_time_edges() -> dict[str, set[str]]:
    return {name: {t for t, run_time, _ in edges if run_time and t in MODULES and t != name}
            for name, edges in GRAPH.items()}


def test_no_import_cycles_at_run_time():
    assert _cycles(run_time_edges()) == []


def test_the_cycle_check_can_fail():
    edges = run_time_edges()
    edges["netsim.core.kernel"] = edges["netsim.core.kernel"] | {"netsim.core.node"}
    assert ["netsim.core.kernel", "netsim.core.node"] in _cycles(edges)


def test_the_layer_check_can_fail():
    assert layer_of("netsim.core.node") < layer_of("netsim.networks.base")
    assert layer_of("netsim.blocks.routing") > layer_of("netsim.networks.base")
    assert layer_of("dpc.mpc.design") > layer_of("netsim.cli")


@pytest.mark.parametrize("package", sorted(n for n, p in MODULES.items()
                                           if p.name == "__init__.py" and "." in n))
def test_every_package_says_what_it_owns_and_may_import(package):
    doc = ast.get_docstring(ast.parse(MODULES[package].read_text())) or ""
    assert "Owns" in doc and "May import" in doc, f"{package}: docstring lacks Owns / May import"


def test_long_modules_say_why():
    long = []
    for name, path in MODULES.items():
        n = len(path.read_text().splitlines())
        if n > LONG_LINES:
            doc = ast.get_docstring(ast.parse(path.read_text())) or ""
            if WHY_LONG not in doc:
                long.append(f"{path.relative_to(ROOT)}: {n} lines, "
                            f"no '{WHY_LONG}' in its docstring")
    assert not long, "\n".join(long)


#: SimPy's private attributes: an ``Environment``'s (read on something called
#: ``env``) and an ``Event``'s (on anything).
ENV_PRIVATE = {"_now", "_queue", "_eid", "_active_proc"}
EVENT_PRIVATE = {"_value", "_ok", "_defused"}
ADAPTER = "netsim.core.simpy_adapter"


def _is_env(node: ast.AST) -> bool:
    return (isinstance(node, ast.Name) and node.id == "env") or \
        (isinstance(node, ast.Attribute) and node.attr == "env")


def simpy_private_uses(tree: ast.AST) -> list[int]:
    """Lines reading SimPy's internals: as attributes, or named in strings
    (``attrgetter("env._now")``, ``getattr(env, "_now")``)."""
    named = {f"env.{a}" for a in ENV_PRIVATE}
    return [n.lineno for n in ast.walk(tree) if (isinstance(n, ast.Attribute) and (
        n.attr in EVENT_PRIVATE or (n.attr in ENV_PRIVATE and _is_env(n.value))))
        or (isinstance(n, ast.Constant) and isinstance(n.value, str)
            and (n.value in ENV_PRIVATE or any(x in n.value for x in named)))]


def test_simpy_internals_only_in_the_adapter():
    bad = [f"{MODULES[name].relative_to(ROOT)}:{line}"
           for name, path in MODULES.items() if name != ADAPTER
           for line in simpy_private_uses(ast.parse(path.read_text()))]
    assert not bad, "SimPy internals outside the adapter:\n" + "\n".join(bad)
    # and the check sees them where they are
    assert len(simpy_private_uses(ast.parse(MODULES[ADAPTER].read_text()))) >= 3
