"""The layers of docs/architecture.md: every import inside rmp (lazy ones too) points down or
sideways within a layer, and no modules import each other in a cycle."""

from __future__ import annotations

import ast
from pathlib import Path

import rmp

LAYERS = (
    "errors",
    "runtime",
    "geometry",
    "world",
    "control",
    "sim",
    "config",
    "flights",
    "output",
    "infra",
    "studies",
    "reproduce",
    "api",
    "cli",
    "examples",
)
ROOT = Path(rmp.__file__).parent


def _module(path: Path) -> str:
    parts = path.relative_to(ROOT.parent).with_suffix("").parts
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def _layer(module: str) -> int:
    """The index of ``module``'s layer in LAYERS; -1 for a package that is in none."""
    name = (module.split(".") + [""])[1]
    name = {"": "errors", "__main__": "cli"}.get(name, name)
    return LAYERS.index(name) if name in LAYERS else -1


def _imports(path: Path, module: str) -> set[str]:
    package = module if path.name == "__init__.py" else module.rpartition(".")[0]
    found = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.Import):
            found |= {a.name for a in node.names if a.name.split(".")[0] == "rmp"}
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                base = ".".join(
                    package.split(".")[: len(package.split(".")) - node.level + 1] + ([base] if base else [])
                )
            if base.split(".")[0] == "rmp":
                found |= {
                    f"{base}.{a.name}"
                    if (ROOT.parent / f"{base}.{a.name}".replace(".", "/")).exists()
                    or (ROOT.parent / (f"{base}.{a.name}".replace(".", "/") + ".py")).exists()
                    else base
                    for a in node.names
                }
    return found


GRAPH = {_module(p): _imports(p, _module(p)) for p in sorted(ROOT.rglob("*.py"))}


def test_every_module_belongs_to_a_layer():
    assert _layer("rmp.elsewhere.module") == -1  # the check can fail
    strays = [module for module in GRAPH if _layer(module) < 0]
    assert not strays, strays


def test_imports_point_down_the_layers():
    upward = [
        f"{m} ({LAYERS[_layer(m)]}) imports {t} ({LAYERS[_layer(t)]})"
        for m, targets in GRAPH.items()
        for t in targets
        if _layer(t) > _layer(m)
    ]
    assert not upward, "\n".join(upward)


def test_no_import_cycles():
    state: dict[str, str] = {}

    def visit(m: str, path: tuple[str, ...]) -> None:
        state[m] = "open"
        for t in sorted(GRAPH.get(m, ())):
            assert state.get(t) != "open", "cycle: " + " -> ".join(path[path.index(t) :] + (t,))
            if t not in state:
                visit(t, path + (t,))
        state[m] = "done"

    for m in GRAPH:
        if m not in state:
            visit(m, (m,))


def test_only_the_config_layer_sees_hydras_and_omegaconfs_nodes():
    """Composition and validation turn the nodes into the typed config once (rmp.config); no
    module above imports DictConfig or OmegaConf (or hydra)."""
    seen = []
    for path in sorted(ROOT.rglob("*.py")):
        module = _module(path)
        if module.startswith("rmp.config"):
            continue
        for node in ast.walk(ast.parse(path.read_text())):
            names = []
            if isinstance(node, ast.Import):
                names = [a.name for a in node.names]
            elif isinstance(node, ast.ImportFrom):
                names = [node.module or ""]
            seen += [f"{module} imports {n}" for n in names if n.split(".")[0] in ("omegaconf", "hydra")]
    assert not seen, "\n".join(seen)
