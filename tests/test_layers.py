"""The package's layers import one way (docs/architecture.md): every ``import pregme.X`` in every
module, lazy ones inside functions included, goes to the module's own layer or one it may use."""

from __future__ import annotations

import ast
from pathlib import Path

import pregme

LEAVES = {"errors", "vehicle", "metrics", "models", "_core"}  # models: the vehicle tables and MJCF (data)
MAY_USE = {  # layer -> the layers (besides the leaves and itself) it may import
    "control": set(),
    "controllers": {"control"},
    "scenarios": set(),
    "sim": {"control", "controllers", "scenarios"},
    "plotting": set(),
    "report": set(),
    "experiments": {"control", "controllers", "scenarios", "sim", "plotting", "report"},
    "cli": {"control", "controllers", "scenarios", "sim", "plotting", "report", "experiments"},
}
COMPILED = {"_sim": "sim"}  # compiled modules that belong to a layer (pregme._sim: the compiled trial loop)
PACKAGE = Path(pregme.__file__).parent


def _layer(module: str) -> str | None:
    parts = module.split(".")
    return parts[1] if parts[0] == "pregme" and len(parts) > 1 else None


def _imports(path: Path):
    for node in ast.walk(ast.parse(path.read_text(), str(path))):
        if isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            yield node.lineno, node.module, [a.name for a in node.names]
        elif isinstance(node, ast.Import):
            for a in node.names:
                yield node.lineno, a.name, []


def test_every_module_imports_only_its_own_layer_the_leaves_and_the_layers_below():
    bad = []
    for path in sorted(PACKAGE.rglob("*.py")):
        rel = path.relative_to(PACKAGE)
        own = rel.parts[0].removesuffix(".py")
        if own in LEAVES or own == "__init__":
            allowed = set()  # leaves and the package itself import no layer
        else:
            assert own in MAY_USE, f"{rel}: layer {own!r} is not in MAY_USE; say where it sits"
            allowed = MAY_USE[own] | {own}
        for line, module, names in _imports(path):
            targets = [_layer(module)]
            if module == "pregme":  # from pregme import _core, __version__ ...
                targets = [n for n in names if n != "__version__"]
            for target in targets:
                target = COMPILED.get(target, target)
                if target is None or target in LEAVES or target in allowed:
                    continue
                bad.append(f"{rel}:{line} imports pregme.{target}")
    assert not bad, "imports against the layers:\n" + "\n".join(bad)


def test_the_leaves_import_nothing_of_the_package_but_other_leaves():
    for name in ("errors", "vehicle", "metrics"):
        for line, module, names in _imports(PACKAGE / f"{name}.py"):
            layer = _layer(module)
            assert layer is None or layer in LEAVES, f"{name}.py:{line} imports {module}"
