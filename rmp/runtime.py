"""jax's process-wide runtime, set up once for every layer that compiles (world's field
derivatives, sim's flights, studies' gradients): float64, the persistent compilation cache,
the compile-time telemetry, and content keys under which compiled functions are shared."""

from __future__ import annotations

import dataclasses
import gc
import hashlib
import io
import os
import pickle
import sys
import threading
from functools import lru_cache
from pathlib import Path

KEPT_MAGIC = "rmp-kept-1"  # the first word of a kept file's header (keep)
CACHE_ENV = "RMP_JAX_CACHE"  # the persistent compilation cache's folder ("" turns it off)
_SET_UP: list = []
# XLA's earlier CPU emitters: a first call 0.66-0.76x, flights 0.88x the default's (docs/engine.md)
XLA_CPU_FLAG = "--xla_cpu_use_fusion_emitters=false"
_COMPILING = {"seconds": 0.0}
_COMPILE_EVENTS = (
    "/jax/core/compile/jaxpr_trace_duration",
    "/jax/core/compile/jaxpr_to_mlir_module_duration",
    "/jax/core/compile/backend_compile_duration",
)


def collect_less() -> None:
    """Python's cycle collector at a first generation of 10 000 new objects (700 by default): a
    command's start-up makes about a million objects that live to its end, and collecting
    them over and over took 0.2 s of a 2 s flight (docs/engine.md)."""
    gc.set_threshold(10_000, 10, 10)


def quiet_numpy() -> None:
    """Silence numpy's floating-point RuntimeWarnings (overflow, invalid value, ...): a flight
    that produces them is recorded as diverged, with its reason, not warned about on stderr."""
    import warnings

    warnings.filterwarnings(
        "ignore", r"(overflow|invalid value|divide by zero|underflow) encountered", RuntimeWarning
    )


def cache_folder() -> Path | None:
    """Where compiled flights are kept: $RMP_JAX_CACHE, else the user's cache folder."""
    value = os.environ.get(CACHE_ENV)
    if value is not None:
        return Path(value).expanduser() if value else None
    base = os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache"
    return Path(base) / "rmp" / "jax"


def kept(kind: str, key: str) -> Path | None:
    """Where a file of ``kind`` (a folder beside jax's cache) keyed ``key`` is kept; None when
    the cache is off."""
    folder = cache_folder()
    return None if folder is None else folder / kind / key


def keep(path: Path, data: bytes) -> None:
    """Write ``data`` to ``path`` whole or not at all (a process or thread reading it at once
    sees the old file or the new), behind a header of its key (the file's name) and the
    sha256 of ``data`` (:func:`read_kept`); a read-only cache keeps nothing."""
    temporary = path.with_name(f".{path.name}.{os.getpid()}.{threading.get_ident()}.tmp")
    header = f"{KEPT_MAGIC} {path.name} {hashlib.sha256(data).hexdigest()}\n".encode()
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        temporary.write_bytes(header + data)
        os.replace(temporary, path)
    except OSError:
        temporary.unlink(missing_ok=True)


def read_kept(path: Path | None) -> bytes | None:
    """What :func:`keep` wrote at ``path``; None when there is none, or (with a one-line note
    on stderr) when its header names another key or another content's hash: a cache entry
    copied over another, edited or damaged is never used, only made again."""
    if path is None or not path.is_file():
        return None
    whole = path.read_bytes()
    head, _, data = whole.partition(b"\n")
    if head.split() != [KEPT_MAGIC.encode(), path.name.encode(), hashlib.sha256(data).hexdigest().encode()]:
        print(
            f"rmp: note: ignoring the cached {path.parent.name}/{path.name}: it does not match its key "
            "and content; making it again",
            file=sys.stderr,
        )
        return None
    return data


def _compile_listener(event: str, duration: float, **_) -> None:
    if event in _COMPILE_EVENTS:
        _COMPILING["seconds"] += duration


def compile_seconds() -> float:
    """Seconds this process has spent tracing, lowering and compiling (or loading) jax programs."""
    return _COMPILING["seconds"]


def set_up_jax() -> None:
    """Turn on float64, XLA's earlier CPU emitters and the persistent compilation cache, and
    count compile time (once). These settings are process-wide (the README's API section says
    so): rmp computes in float64, and it sets the emitters only where XLA_FLAGS does not name
    them and jax has made no backend yet, and the cache folder only where the process has not
    chosen one."""
    if _SET_UP:
        return
    import jax
    from jax._src import xla_bridge

    flags = os.environ.get("XLA_FLAGS", "")
    # XLA reads XLA_FLAGS as jax makes its backends, jax's cache keys read it at every compile:
    # set once a process has compiled, it would label programs of the default emitters
    if XLA_CPU_FLAG.split("=")[0] not in flags and not xla_bridge.backends_are_initialized():
        os.environ["XLA_FLAGS"] = f"{flags} {XLA_CPU_FLAG}".strip()

    jax.config.update("jax_enable_x64", True)
    folder = cache_folder()
    if folder is not None and not jax.config.jax_compilation_cache_dir:
        jax.config.update("jax_compilation_cache_dir", str(folder))
        jax.config.update("jax_persistent_cache_min_compile_time_secs", 0.0)
        jax.config.update("jax_persistent_cache_min_entry_size_bytes", 0)
    jax.monitoring.register_event_duration_secs_listener(_compile_listener)
    _SET_UP.append(True)


class _Pickler(pickle.Pickler):
    def __init__(self, file, modules: set) -> None:
        super().__init__(file, protocol=5)
        self.modules = modules

    def reducer_override(self, obj):
        if dataclasses.is_dataclass(obj) and not isinstance(obj, type):
            return type(obj), tuple(getattr(obj, f.name) for f in dataclasses.fields(obj))
        if callable(obj) and "<" in getattr(obj, "__qualname__", ""):  # a lambda or a local: by identity
            self.modules.add("<local>")
            return id, (id(obj),)
        if callable(obj):
            self.modules.add(getattr(obj, "__module__", None) or "<unknown>")
        return NotImplemented


def content_key(obj, modules: set | None = None) -> str:
    """A digest of ``obj``'s content (dataclasses by their fields, module-level functions and
    classes by name, lambdas and local ones by identity): equal for equal configurations, so
    compiled functions can be shared between equal objects. ``modules`` collects the modules
    of the functions and classes named (``<local>`` for one taken by identity)."""
    buffer = io.BytesIO()
    _Pickler(buffer, set() if modules is None else modules).dump(obj)
    return hashlib.sha256(buffer.getvalue()).hexdigest()


def rmp_only(modules: set) -> bool:
    """Whether the code ``modules`` name is all rmp's (or numpy's), so that a key made of its
    content and :func:`source_hash` holds across processes and edits."""
    return all(m.split(".")[0] in ("rmp", "numpy") for m in modules)


@lru_cache(maxsize=None)
def source_hash() -> str:
    """A hash of rmp's own source files, every subpackage's: what was made by other code is not reused."""
    digest = hashlib.sha256()
    package = Path(__file__).resolve().parent
    for path in sorted(package.rglob("*.py")):
        digest.update(str(path.relative_to(package)).encode() + b"\0" + path.read_bytes())
    return digest.hexdigest()
