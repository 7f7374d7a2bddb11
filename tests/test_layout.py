"""The package's layers (README, "How the code is laid out"), read from the source with `ast`.

robot <- engines <- study <- export <- cli: a module imports only from its own layer or the
ones before it, no library module imports a command module, and every MJX private name
(`mujoco.mjx._src`, `._impl`) lives in engines/mjx_private.py.
"""

from __future__ import annotations

import ast
import functools
import re
from pathlib import Path

ROOT = Path(__file__).parents[1]
PACKAGE = ROOT / "wallbot_mjx"
LAYERS = ("robot", "engines", "study", "export", "cli")
# The longest chain of imports between the package's modules: a command, its export or study
# module, an engine, the fold and the robot's model below it fit in 8; a longer chain means a
# module reaches across a layer it should take from its caller.
MAX_CHAIN = 8


def module_name(path: Path) -> str:
    parts = list(path.relative_to(ROOT).with_suffix("").parts)
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def _without_type_checking(tree: ast.Module) -> ast.Module:
    """The module without its `if TYPE_CHECKING:` blocks: imports for annotations never run."""
    tree.body = [
        node for node in tree.body if not (isinstance(node, ast.If) and ast.unparse(node.test) == "TYPE_CHECKING")
    ]
    return tree


@functools.cache
def graph() -> dict[str, set[str]]:
    """module -> the package modules it imports (at any depth of its code)."""
    modules = {module_name(p): p for p in PACKAGE.rglob("*.py")}
    edges = {}
    for name, path in modules.items():
        targets = set()
        for node in ast.walk(_without_type_checking(ast.parse(path.read_text()))):
            if isinstance(node, ast.ImportFrom) and node.module and node.module.startswith("wallbot_mjx"):
                for alias in node.names:
                    full = f"{node.module}.{alias.name}"
                    targets.add(full if full in modules else node.module)
            elif isinstance(node, ast.Import):
                targets |= {a.name for a in node.names if a.name.startswith("wallbot_mjx")}
        edges[name] = {t for t in targets if t in modules and t != name}
    return edges


def layer(module: str) -> int:
    parts = module.split(".")
    return LAYERS.index(parts[1]) if len(parts) > 1 and parts[1] in LAYERS else -1


def test_imports_point_one_way():
    backwards = [(a, b) for a, targets in graph().items() for b in targets if layer(b) > layer(a)]
    assert not backwards, f"a module imports a later layer: {backwards}"


def test_no_library_module_imports_a_command_module():
    offenders = [
        (a, b)
        for a, targets in graph().items()
        for b in targets
        if b.startswith("wallbot_mjx.cli") and not a.startswith("wallbot_mjx.cli")
    ]
    assert not offenders


def longest_chain() -> list[str]:
    edges = graph()

    @functools.cache
    def chain(module: str) -> tuple[str, ...]:
        below = [chain(t) for t in edges[module] if t != "wallbot_mjx"]
        return (module, *max(below, key=len, default=()))

    return list(max((chain(m) for m in edges), key=len))


def test_import_chains_are_short():
    chain = longest_chain()
    assert len(chain) <= MAX_CHAIN, " -> ".join(chain)


def test_mjx_private_names_live_in_one_module():
    private = re.compile(r"mujoco\.mjx\._src|mjx\._src|\._impl\b")
    allowed = PACKAGE / "engines" / "mjx_private.py"
    offenders = [
        str(p.relative_to(ROOT))
        for folder in ("wallbot_mjx", "benchmarks", "tests")
        for p in (ROOT / folder).rglob("*.py")
        if p not in (allowed, Path(__file__)) and private.search(p.read_text())
    ]
    assert not offenders


def _parameters(function: ast.FunctionDef) -> list[tuple[str, str, bool]]:
    """(name, kind, has a default) of each parameter, `self` left out."""
    args = function.args
    positional = args.posonlyargs + args.args
    defaults = [False] * (len(positional) - len(args.defaults)) + [True] * len(args.defaults)
    out = [(a.arg, "positional", d) for a, d in zip(positional, defaults)]
    out += [(a.arg, "keyword", d is not None) for a, d in zip(args.kwonlyargs, args.kw_defaults)]
    return [p for p in out if p[0] != "self"]


def _function(path: Path, name: str, within: str | None = None) -> ast.FunctionDef:
    body = ast.parse(path.read_text()).body
    if within:
        body = next(n for n in body if isinstance(n, ast.ClassDef) and n.name == within).body
    return next(n for n in body if isinstance(n, ast.FunctionDef) and n.name == name)


def test_every_engine_satisfies_the_engine_protocol():
    """Each module of engines.ENGINES has a simulate_batch with engines.Engine's parameters, read from
    the source (the Warp engine's module needs warp-lang to import)."""
    from wallbot_mjx.engines import ENGINES

    want = _parameters(_function(PACKAGE / "engines" / "__init__.py", "__call__", within="Engine"))
    assert [name for name, _, _ in want] == ["designs", "inclinations_deg", "cfg", "threads", "devices"]
    for engine, module in ENGINES.items():
        path = ROOT / (module.replace(".", "/") + ".py")
        assert _parameters(_function(path, "simulate_batch")) == want, engine


# The MjSpec builder reads as named steps (options, wall, body, legs, pairs, actuators), each a screen.
SPEC_FUNCTION_LINES = 40


def test_the_spec_builder_is_short_steps():
    tree = ast.parse((PACKAGE / "robot" / "spec.py").read_text())
    long = [
        (node.name, node.end_lineno - node.lineno + 1)
        for node in ast.walk(tree)
        if isinstance(node, ast.FunctionDef) and node.end_lineno - node.lineno + 1 > SPEC_FUNCTION_LINES
    ]
    assert not long, f"functions of robot/spec.py over {SPEC_FUNCTION_LINES} lines: {long}"
