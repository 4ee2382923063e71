"""A user's field, named by a config's ``_target_``: judged before it is loaded and before it is
called (the trust model, docs/reliability.md), and the files of the user's code it depends on
(for checkpoint keys)."""

from __future__ import annotations

import functools
import importlib
import importlib.util
import inspect
import sys
from pathlib import Path

import numpy as np

from rmp.config.schema import RmpConfig
from rmp.errors import UserError, one_line
from rmp.geometry.arrays import jax_numpy
from rmp.world.fields import CoordinateField, SmoothField


def user_field(node: dict, path: str, engine: str = "numpy") -> SmoothField:
    """The user's field ``node._target_``: a plain Python function fn(x, y, z) -> 3 components or
    a SmoothField subclass, defined in a module of the working directory (or rmp's own
    examples), loaded by rmp and called with the coordinates and the node's other keys, which
    must be numbers (the trust model, docs/reliability.md). Judged before anything runs: the
    module by where its file is, the object by what it is and where it is defined, its
    signature by binding the arguments it will get. Checked once as the engine will use it:
    on jax arrays under autodiff (jax), else on real, complex and jet arguments."""
    target = node["_target_"]
    kwargs = {k: v for k, v in node.items() if not k.startswith("_")}  # numbers (rmp.config.validate)
    before = set(sys.modules)
    module, made = _imported(target, path)
    if isinstance(made, type) and issubclass(made, SmoothField) and made.__module__ == module.__name__:
        _bind(made, (), kwargs, target, path)
        try:
            made = made(**kwargs)
        except Exception as exc:  # noqa: BLE001 - the user's code: report what failed, in one line
            raise UserError(
                f"{path}._target_ = {target} cannot be built: {type(exc).__name__}: {one_line(exc)[:200]}"
            ) from None
    elif (
        inspect.isfunction(made) and made.__qualname__ == made.__name__ and made.__module__ == module.__name__
    ):
        _bind(made, (0.0, 0.0, 0.0), kwargs, target, path)
        made = CoordinateField(functools.partial(made, **kwargs))
    else:
        kind = (
            "a class"
            if isinstance(made, type)
            else "a method"
            if inspect.isfunction(made) and made.__qualname__ != made.__name__
            else f"defined in {made.__module__}, not in {module.__name__}"
            if inspect.isfunction(made)
            else type(made).__name__
        )
        raise UserError(
            f"{path}._target_ = {target} is {kind}; it must name a plain Python function "
            "fn(x, y, z) or a subclass of rmp.world.fields.SmoothField, defined in that module"
        )
    probe = np.array([[0.1, 0.2, 0.3]])
    try:
        made(probe)
        if engine == "jax":
            probe = jax_numpy().asarray(probe)
        values = made(probe)
        made.with_jacobian(probe)
        made.flow_derivatives(probe[0], order=2)
    except Exception as exc:  # noqa: BLE001 - the user's code: report what failed, in one line
        advice = (
            "jax cannot trace it: write it with the array namespace of its input, xp = "
            "rmp.geometry.arrays.namespace(x), or fly it with sim.engine=numpy"
            if engine == "jax"
            else "under sim.engine=numpy use arithmetic and numpy's exp, sin, cos, tanh, sqrt "
            "(complex steps and jets), or fly it with sim.engine=jax (any jax.numpy function)"
        )
        raise UserError(
            f"{path}._target_ = {target} cannot be differentiated: {advice}; {type(exc).__name__}: "
            f"{one_line(exc)[:200]}"
        ) from None
    if values.shape != (1, 3):
        raise UserError(
            f"{path}._target_ = {target} must return three components; got shape {values.shape[1:]}"
        )
    found = set(_user_files(module, set(sys.modules) - before)) | set(USER_FILES.get(target, ()))
    USER_FILES[target] = tuple(sorted(found))  # what an earlier call loaded stays recorded
    return made


def _bind(made, args: tuple, kwargs: dict, target: str, path: str) -> None:
    """Refuse a field whose signature does not take the arguments it will be called with."""
    try:
        inspect.signature(made).bind(*args, **kwargs)
    except (TypeError, ValueError) as exc:
        want = "fn(x, y, z, ...)" if args else "the class"
        raise UserError(
            f"{path}._target_ = {target}: {want} does not take the config's arguments "
            f"({', '.join(kwargs) or 'none'}): {one_line(exc)}"
        ) from None


EXAMPLES = "rmp.examples"  # rmp's own example fields, installed with it
USER_FILES: dict[str, tuple[Path, ...]] = {}  # target -> the user's source files it loaded


def _imported(target: str, path: str):
    """(module, object) that ``target`` (module.attribute) names: rmp's examples, or a module of
    the working directory, judged by where its file is before it is loaded (never an installed
    or standard-library module, never a ``__main__``), then loaded by rmp from that file."""
    module, _, name = target.rpartition(".")
    if not module or not name or not all(part.isidentifier() for part in target.split(".")):
        raise UserError(f"{path}._target_ = {target}: must be module.function, e.g. mine.swirl")
    if "__main__" in module.split("."):
        raise UserError(f"{path}._target_ = {target}: a __main__ module is a program, not a field")
    if module.split(".")[0] == "rmp" and not (module == EXAMPLES or module.startswith(EXAMPLES + ".")):
        raise UserError(f"{path}._target_ = {target}: of rmp's own modules only {EXAMPLES} holds fields")
    if module == EXAMPLES or module.startswith(EXAMPLES + "."):
        try:
            loaded = importlib.import_module(module)
        except ImportError as exc:
            raise UserError(f"{path}._target_ = {target}: cannot import it ({one_line(exc)[:200]})") from None
    else:
        loaded = _working_directory_module(module, target, path)
    if not hasattr(loaded, name):
        raise UserError(f"{path}._target_ = {target}: {module} has no {name!r}")
    return loaded, getattr(loaded, name)


def _working_directory_module(module: str, target: str, path: str):
    """The module ``module`` loaded from its file in the working directory (a package's parents
    first), after checking that every file it comes from lies there."""
    import importlib.machinery

    root = Path.cwd().resolve()
    search, parent, loaded = [str(root)], None, None
    names = module.split(".")
    for i, part in enumerate(names):
        full = ".".join(names[: i + 1])
        spec = None if search is None else importlib.machinery.PathFinder.find_spec(full, search)
        origin = (
            Path(spec.origin).resolve() if spec is not None and spec.has_location and spec.origin else None
        )
        if origin is None or not origin.is_relative_to(root):
            raise UserError(
                f"{path}._target_ = {target}: {full} is not a module of the working directory {root}; "
                "a field is a module of yours in the folder rmp runs in, or rmp.examples "
                "(installed and standard-library modules are never loaded from a config)"
            )
        existing = sys.modules.get(full)
        if existing is not None:
            if Path(getattr(existing, "__file__", "") or "/").resolve() != origin:
                raise UserError(
                    f"{path}._target_ = {target}: a module named {full} is already loaded from elsewhere"
                )
            loaded = existing
        else:
            if str(root) not in sys.path:  # the user's module may import its neighbours
                sys.path.append(str(root))
            loaded = importlib.util.module_from_spec(spec)
            sys.modules[full] = loaded
            try:
                spec.loader.exec_module(loaded)
            except BaseException as exc:
                del sys.modules[full]
                if not isinstance(exc, Exception):
                    raise
                raise UserError(
                    f"{path}._target_ = {target}: importing {full} failed: {type(exc).__name__}: "
                    f"{one_line(exc)[:200]}"
                ) from None
            if parent is not None:
                setattr(parent, part, loaded)
        parent, search = loaded, spec.submodule_search_locations
    return loaded


def _user_files(module, new: set[str]) -> tuple[Path, ...]:
    """The source files of the user's code a field depends on: its module's, and those of every
    module of the working directory it imports (an import statement anywhere in its source,
    read from the file: at the top, inside a function, of a number), refers to in its namespace
    or loaded while it was loaded and probed (importlib), transitively; rmp's own excluded."""
    import types

    root, own = Path.cwd().resolve(), Path(__file__).resolve().parent.parent

    def mine(f) -> Path | None:
        p = Path(f).resolve() if f else None
        return p if p is not None and p.is_relative_to(root) and not p.is_relative_to(own) else None

    found, seen = set(), set()
    stack = [module.__name__, *new]
    while stack:
        name = stack.pop()
        if name in seen or (path := mine(_source_of(name, root))) is None:
            continue
        seen.add(name)
        found.add(path)
        stack += _imported_names(path, name)
        for value in vars(sys.modules.get(name, types.ModuleType(name))).values():
            owner = value if isinstance(value, types.ModuleType) else None
            if inspect.isfunction(value) or inspect.isclass(value):
                owner = sys.modules.get(getattr(value, "__module__", None) or "")
            if owner is not None:
                stack.append(owner.__name__)
    return tuple(sorted(found))


def _source_of(name: str, root: Path) -> str | None:
    """The file of module ``name``: the loaded module's, else the one it would load from
    ``root`` (an import not yet run), without running it."""
    import importlib.machinery

    loaded = sys.modules.get(name)
    if loaded is not None:
        return getattr(loaded, "__file__", None)
    search: list | None = [str(root)]
    spec = None
    for i, part in enumerate(name.split(".")):
        spec = (
            None
            if search is None
            else importlib.machinery.PathFinder.find_spec(".".join(name.split(".")[: i + 1]), search)
        )
        if spec is None:
            return None
        search = spec.submodule_search_locations
    return spec.origin if spec is not None and spec.has_location else None


def _imported_names(path: Path, name: str) -> set[str]:
    """Every module an import statement of module ``name``'s source ``path`` names, anywhere in it."""
    import ast

    try:
        tree = ast.parse(path.read_bytes())
    except (OSError, SyntaxError, ValueError):
        return set()
    package = name if path.name == "__init__.py" else name.rpartition(".")[0]
    names = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            modules = [a.name for a in node.names]
        elif isinstance(node, ast.ImportFrom):
            try:
                base = importlib.util.resolve_name("." * node.level + (node.module or ""), package)
            except (ImportError, ValueError):
                continue
            modules = [base] + [f"{base}.{a.name}" for a in node.names if a.name != "*"]
        else:
            continue
        for module in modules:
            parts = module.split(".")
            names.update(".".join(parts[: i + 1]) for i in range(len(parts)))
    return names


def user_modules(cfg: RmpConfig) -> list[Path]:
    """The source files of the user code the fields of ``cfg`` load (for checkpoint keys): each
    field's module and the user modules it depends on, transitively."""
    files = set()
    for name in ("field", "alt_field"):
        target = getattr(cfg, name).get("_target_")
        if isinstance(target, str) and "." in target and not target.startswith(EXAMPLES + "."):
            if target not in USER_FILES:
                user_field(getattr(cfg, name), name, cfg.sim.engine)
            files |= set(USER_FILES[target])
    return sorted(files)
