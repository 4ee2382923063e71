"""What a study is to the rest of rmp (docs/architecture.md, "Adding a study"): one package under
``rmp/studies/`` whose ``__init__`` declares a :class:`Study` (or, for a command of its own,
its :class:`Drawn` figures), whose ``work`` module plans, flies and sums up, and whose
``figures`` module draws. The registry lists the objects; the command line, ``rmp plot`` and
``rmp verify`` go through them. Nothing heavy is imported until a study's work is asked for,
so that ``rmp --help`` lists every study in a fraction of a second."""

from __future__ import annotations

import importlib
from dataclasses import dataclass
from pathlib import Path
from types import ModuleType
from typing import TYPE_CHECKING, Any, Sequence

if TYPE_CHECKING:
    from rmp.infra.executors import Mapper, Progress


@dataclass(frozen=True)
class Table:
    """A file a study writes, at the top of its folder, and the columns it must hold (finite)."""

    name: str
    columns: tuple[str, ...] = ()


@dataclass(frozen=True)
class Drawn:
    """The figures a package draws from a folder: ``figure`` stem -> the table whose presence
    draws it (``drawn``), by ``package``.figures.figures(folder) -> [(stem, Figure)]."""

    package: str
    tables: tuple[Table, ...]
    drawn: tuple[tuple[str, str], ...]  # (trigger table, figure stem)

    def part(self, name: str) -> ModuleType:
        """The package's module ``name`` (``work`` or ``figures``), imported when first asked for."""
        return importlib.import_module(f"{self.package}.{name}")

    def draws(self, folder: Path) -> bool:
        """Whether ``folder`` holds a table this package draws from."""
        return bool(self.expected_figures(folder))

    def figures(self, folder: Path) -> list[tuple[str, Any]]:
        """[(stem, matplotlib Figure)] of every table of ``folder`` this package draws from."""
        return self.part("figures").figures(Path(folder))

    def expected_figures(self, folder: Path) -> list[str]:
        """The figure stems :meth:`figures` draws from ``folder``."""
        return [stem for trigger, stem in self.drawn if (Path(folder) / trigger).is_file()]


@dataclass(frozen=True)
class Study(Drawn):
    """A study of one shape (``rmp <command> OVERRIDES``): one config per experiment with
    ``controller`` unless one is chosen; ``work.plan(cfgs)`` checks and plans before anything
    flies; ``work.study(cfgs, plan, out, mapper, progress)`` flies and returns {path: table or
    text}; ``work.terminal(cfgs, outputs, out)`` is what the terminal shows."""

    command: str = ""
    doc: str = ""
    examples: tuple[str, ...] = ()
    controller: str = "preconditioned"
    section: str = ""  # its config section (study.NAME), whose keys its --help lists
    sets_plant: bool = False  # it flies a plant of its own choice (peer: rotorpy): vehicle= is for it

    def plan(self, cfgs: Sequence[Any]) -> Any:
        return self.part("work").plan(cfgs)

    def run(
        self, cfgs: Sequence[Any], plan: Any, out: Path, mapper: Mapper, progress: Progress = None
    ) -> dict:
        return self.part("work").study(cfgs, plan, out, mapper, progress)

    def terminal(self, cfgs: Sequence[Any], outputs: dict, out: Path) -> str:
        return self.part("work").terminal(cfgs, outputs, out)
