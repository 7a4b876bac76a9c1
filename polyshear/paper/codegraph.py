"""The package's import graph, read from its source with `ast` (nothing is imported).

Used by the cache (`polyshear.paper.cache`: a step's key fingerprints the code its function
can run) and by the test that the package has no import cycle.

An edge A → B means a statement of A imports B, wherever it stands (module level or inside
a function): ``import polyshear.b``, ``from polyshear.b import x``, ``from polyshear import
b`` when b is a submodule (else the edge goes to ``polyshear``), relative imports resolved
against A's package, ``importlib.import_module("polyshear.b")`` with a literal name. Only the module named is an edge, not the packages above it that
Python also runs on the way (their ``__init__`` would otherwise sit in every closure).

`function_closure` is the closure of one function: the function's own body, the
module-level definitions of its module it names (functions, classes, constants,
followed transitively), and the import closure of every package module that these
bindings or the local imports inside them come from. The rest of the function's
module (other step functions, its top-level imports) is left out, so one module can
hold the step functions of several kinds with each kind's closure being what it runs.
"""

from __future__ import annotations

import ast
import functools
from dataclasses import dataclass
from pathlib import Path

PACKAGE = "polyshear"


@dataclass(frozen=True)
class Tree:
    """A source tree of the package: ``root`` is the folder holding ``polyshear/``."""

    root: Path

    def file(self, module: str) -> Path | None:
        """The source file of ``module`` (a ``.py`` module or a package's ``__init__``), or None."""
        base = self.root.joinpath(*module.split("."))
        for candidate in (base.with_suffix(".py"), base / "__init__.py"):
            if candidate.is_file():
                return candidate
        return None

    def is_package(self, module: str) -> bool:
        return (self.root.joinpath(*module.split(".")) / "__init__.py").is_file()

    def modules(self) -> list[str]:
        """Every module of the package, sorted."""
        names = []
        for path in sorted((self.root / PACKAGE).rglob("*.py")):
            parts = path.relative_to(self.root).with_suffix("").parts
            names.append(".".join(parts[:-1] if parts[-1] == "__init__" else parts))
        return sorted(names)

    def parse(self, module: str) -> ast.Module:
        """The module's syntax tree (shared between callers: do not modify it)."""
        return parse_text(self.file(module).read_text())


@functools.lru_cache(maxsize=1024)
def parse_text(text: str) -> ast.Module:
    return ast.parse(text)


def _base(tree: Tree, module: str, node: ast.ImportFrom) -> str | None:
    if not node.level:
        return node.module
    package = module if tree.is_package(module) else module.rpartition(".")[0]
    parts = package.split(".")
    if node.level - 1 > len(parts) - 1:
        return None
    parts = parts[: len(parts) - (node.level - 1)]
    return ".".join(parts + ([node.module] if node.module else []))


def _ours(name: str | None) -> bool:
    return bool(name) and (name == PACKAGE or name.startswith(PACKAGE + "."))


def _existing(tree: Tree, name: str) -> str:
    """``name`` if it is a module of the tree, else its longest prefix that is."""
    while name and tree.file(name) is None:
        name = name.rpartition(".")[0]
    return name


def bindings(tree: Tree, module: str, node) -> dict[str, str]:
    """Names an import statement binds → the package module each one comes from."""
    out = {}
    if isinstance(node, ast.Import):
        for alias in node.names:
            if _ours(alias.name):
                target = _existing(tree, alias.name)
                out[alias.asname or alias.name.split(".")[0]] = target if alias.asname else PACKAGE
                out.setdefault("." + target, target)  # the module itself, for the edges
    elif isinstance(node, ast.ImportFrom):
        base = _base(tree, module, node)
        if _ours(base):
            for alias in node.names:
                sub = f"{base}.{alias.name}"
                target = sub if tree.file(sub) is not None else _existing(tree, base)
                out[alias.asname or alias.name] = target
                out.setdefault("." + target, target)
    return out


def _imports_by_name(node) -> bool:
    """``importlib.import_module("polyshear....")`` / ``__import__("polyshear....")`` with a literal name."""
    if not (isinstance(node, ast.Call) and node.args and isinstance(node.args[0], ast.Constant)
            and isinstance(node.args[0].value, str) and _ours(node.args[0].value)):
        return False
    f = node.func
    return (isinstance(f, ast.Attribute) and f.attr == "import_module") or (
        isinstance(f, ast.Name) and f.id in ("import_module", "__import__"))


def imports_in(tree: Tree, module: str, nodes) -> set[str]:
    """Package modules imported by any import statement inside ``nodes`` (walked whole)."""
    found = set()
    for top in nodes:
        for node in ast.walk(top):
            if isinstance(node, (ast.Import, ast.ImportFrom)):
                found.update(v for k, v in bindings(tree, module, node).items() if k.startswith("."))
            elif _imports_by_name(node):
                found.add(_existing(tree, node.args[0].value))
    found.discard(module)
    return found


def module_imports(tree: Tree, module: str) -> set[str]:
    """The package modules ``module`` imports (module level and inside functions)."""
    return set(_module_imports(tree, module, tree.file(module).read_text()))


@functools.lru_cache(maxsize=4096)
def _module_imports(tree: Tree, module: str, text: str) -> frozenset:
    return frozenset(imports_in(tree, module, [parse_text(text)]))


def graph(tree: Tree) -> dict[str, set[str]]:
    """Every module → the package modules it imports (module level and inside functions)."""
    return {m: module_imports(tree, m) for m in tree.modules()}


def module_closure(tree: Tree, modules, edges: dict[str, set[str]] | None = None) -> set[str]:
    """``modules`` and everything they import, transitively."""
    edges = edges if edges is not None else {}
    todo, seen = list(modules), set()
    while todo:
        m = todo.pop()
        if m in seen or tree.file(m) is None:
            continue
        seen.add(m)
        if m not in edges:
            edges[m] = module_imports(tree, m)
        todo.extend(edges[m] - seen)
    return seen


def _top_level(tree: Tree, module: str, body) -> tuple[dict[str, ast.AST], dict[str, str]]:
    """(name → the module-level statement defining it, name → package module an import binds)."""
    defs, imported = {}, {}
    for node in body:
        if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef, ast.ClassDef)):
            defs[node.name] = node
        elif isinstance(node, (ast.Assign, ast.AnnAssign, ast.AugAssign)):
            targets = node.targets if isinstance(node, ast.Assign) else [node.target]
            for t in targets:
                for n in ast.walk(t):
                    if isinstance(n, ast.Name):
                        defs.setdefault(n.id, node)
        elif isinstance(node, (ast.Import, ast.ImportFrom)):
            imported.update({k: v for k, v in bindings(tree, module, node).items() if not k.startswith(".")})
    return defs, imported


def function_closure(tree: Tree, module: str, name: str) -> tuple[list[ast.AST], set[str]]:
    """(the statements of ``module`` that ``name`` reaches, in file order; the package
    modules it can run): see the module docstring. The function's decorators are left out
    (they run when the module is imported, not when the function is called)."""
    body = tree.parse(module).body
    defs, imported = _top_level(tree, module, body)
    if name not in defs:
        raise KeyError(f"{module} defines no top-level {name!r}")
    start = defs[name]
    reached: dict[int, ast.AST] = {}
    modules: set[str] = set()
    todo = [start]
    while todo:
        node = todo.pop()
        if id(node) in reached:
            continue
        reached[id(node)] = node
        parts = [node]
        if node is start and getattr(node, "decorator_list", None):
            parts = [p for p in [*getattr(node, "bases", ()), *_defaults(node), *node.body] if p is not None]
        modules |= imports_in(tree, module, parts)
        for part in parts:
            for n in ast.walk(part):
                if isinstance(n, ast.Name):
                    if n.id in defs and id(defs[n.id]) not in reached:
                        todo.append(defs[n.id])
                    elif n.id in imported and n.id not in defs:
                        modules.add(imported[n.id])
    modules.discard(module)
    return [n for n in body if id(n) in reached], module_closure(tree, modules)


def _defaults(node) -> list:
    args = getattr(node, "args", None)
    return [*args.defaults, *args.kw_defaults] if args is not None else []


def cycles(edges: dict[str, set[str]]) -> list[list[str]]:
    """Every strongly connected group of two or more modules (or a module importing itself),
    each as one cycle through it (``[a, b, ..., a]``), sorted."""
    index, low, stack, on, groups = {}, {}, [], set(), []
    counter = [0]

    def connect(v):  # Tarjan, iterative enough for a package of ~100 modules
        index[v] = low[v] = counter[0]
        counter[0] += 1
        stack.append(v)
        on.add(v)
        for w in sorted(edges.get(v, ())):
            if w not in index:
                connect(w)
                low[v] = min(low[v], low[w])
            elif w in on:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            group = []
            while True:
                w = stack.pop()
                on.discard(w)
                group.append(w)
                if w == v:
                    break
            if len(group) > 1 or v in edges.get(v, ()):
                groups.append(sorted(group))

    for v in sorted(edges):
        if v not in index:
            connect(v)
    return sorted(_one_cycle(g, edges) for g in groups)


def _one_cycle(group: list[str], edges) -> list[str]:
    """A shortest cycle through the group's first module, inside the group (breadth first)."""
    start, members = group[0], set(group)
    paths, seen = [[start]], {start}
    while paths:
        path = paths.pop(0)
        for w in sorted(edges.get(path[-1], ())):
            if w == start:
                return path + [start]
            if w in members and w not in seen:
                seen.add(w)
                paths.append(path + [w])
    return group
