"""``rmp verify``: is a reproduction folder complete and intact?"""

from __future__ import annotations

import hashlib
import json
import re
from pathlib import Path
from typing import Sequence

import pandas as pd

from rmp.control.laws import PAPER_LAWS
from rmp.errors import UserError, one_line
from rmp.output import ablation_text, files
from rmp.output.files import read_table

SCHEMA = {
    **{name: files.REFERENCE_COLUMNS for name in files.REFERENCE_FILES.values()},
    files.VECTOR_FIELD: files.VECTOR_FIELD_COLUMNS,
    **{
        files.run_csv(stem, c, files.TRAJECTORY): ("q_x", "q_y")
        for stem in files.PAPER_STEMS
        for c in PAPER_LAWS
    },
    **{
        files.run_csv(stem, c, files.ERRORS): tuple(files.ERROR_COLUMNS)
        for stem in files.PAPER_STEMS
        for c in PAPER_LAWS
    },
}
FIGURES = (
    *(f"{stem}.{ext}" for stem in files.PAPER_STEMS for ext in ("png", "pdf")),
    f"{files.PAPER_STEMS[0]}.gif",
    "compare_lambda.png",
    "compare_lambda.pdf",
)
ABLATION = {
    files.COMPARE_FILES["paired"]: ("lam", "base", "value", "diff", "band"),
    files.COMPARE_FILES["verdicts"]: ("lam",),
    files.COMPARE_FILES["runs"]: ("lam", "pos_rms", "u2_l2", "slow_rate"),
    files.COMPARE_FILES["protocol"]: ("lam", "lower_fraction", "better", "tie", "worse"),
    files.COMPARE_FILES["why"]: ("kq", "kv", "slow_rate", "added_damping_min", "added_damping_max"),
}
PROTOCOL_ORDER = [(e, g) for e in ("exact", "inexact") for g in ("selected gains", "paper's gains")]
SHARE = re.compile(
    r"lower position error: \*\*(\d+) %\*\* of the time; the flights tie within the band (\d+) %"
)


def verify_folder(folder: Path, studies: Sequence = ()) -> list[str]:
    """One line per check passed; the first failure raises a UserError naming the file. A
    folder of one of ``studies`` (rmp.infra.study.Study) is checked by :func:`verify_study`."""
    folder = Path(folder)
    if not folder.is_dir():
        raise UserError(f"{folder} is not a folder")
    if not (folder / files.MANIFEST).is_file() and not files.made_by(folder, "reproduce"):
        for study in studies:
            if files.made_by(folder, study.command):
                return verify_study(folder, study)
        raise UserError(
            f"{folder} is not a folder rmp reproduce or a study wrote (it has no {files.MANIFEST} and its "
            "provenance.json names no study); rmp verify checks them, e.g. rmp verify outputs/paper"
        )
    return verify_reproduction(folder)


def verify_reproduction(folder: Path) -> list[str]:
    """A folder of rmp reproduce: the figures' CSVs and the ablation's tables with their columns,
    the figures, every file's sha256 in manifest.json, REPORT.md's protocol lines, the verdict."""
    lines = []
    for name, columns in SCHEMA.items():
        read_table(folder / files.DATA / name, columns)
    lines.append(f"data: {len(SCHEMA)} CSVs of the paper's figures, with their columns, finite")
    for name, columns in ABLATION.items():
        read_table(folder / name, columns)
    lines.append(f"ablation: {', '.join(ABLATION)}, with their columns, finite")
    for name in FIGURES:
        _check_figure(folder / files.FIGURES / name)
    lines.append(f"figures: {', '.join(FIGURES)}")
    manifest_path = folder / files.MANIFEST
    try:
        manifest = json.loads(manifest_path.read_text())
        hashes, others = manifest.get("csv_sha256"), manifest.get("file_sha256")
    except (OSError, ValueError, AttributeError, TypeError) as exc:
        raise UserError(f"{manifest_path} is missing or malformed: {exc}") from None
    for key, table in (("csv_sha256", hashes), ("file_sha256", others)):
        if not isinstance(table, dict) or not all(
            isinstance(k, str) and isinstance(v, str) for k, v in table.items()
        ):
            raise UserError(f"{manifest_path}: {key} must map file paths to sha256 strings")
    for rel, digest in (hashes | others).items():
        path = folder / rel
        if not path.resolve().is_relative_to(folder.resolve()):
            raise UserError(f"{manifest_path} names {rel}, outside {folder}")
        if not path.is_file() or hashlib.sha256(path.read_bytes()).hexdigest() != digest:
            raise UserError(f"{path} does not match its sha256 in {manifest_path}")
    missing = ({str(files.DATA / name) for name in SCHEMA} - set(hashes)) | (
        {files.REPORT, files.COMPARE_MD} - set(others)
    )
    if missing:
        raise UserError(f"{manifest_path} has no sha256 of {sorted(missing)[0]}")
    lines.append(f"manifest.json: {len(hashes)} CSV and {len(others)} other files' sha256 match")
    report = folder / files.REPORT
    try:
        text = report.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as exc:
        raise UserError(f"{report}: {one_line(exc)}") from None
    head = text.split("## The paper's protocol")[0]
    if "**Verdict.**" not in head or "| experiment | measure |" not in head:
        raise UserError(f"{report} does not open with the paired ablation's verdict and its table")
    found = SHARE.findall(text)
    if len(found) != 4:
        raise UserError(
            f"{report} lacks the four fractions of time with the lower position error and their tie "
            "shares (2 experiments x selected and paper gains)"
        )
    lines.append(
        "REPORT.md: the paper's protocol, preconditioned lower position error / tied within the band: "
        + ", ".join(f"{e} {g} {a} % / {b} %" for (e, g), (a, b) in zip(PROTOCOL_ORDER, found))
    )
    tabs = {key: pd.read_csv(folder / name) for key, name in files.COMPARE_FILES.items()}
    return lines + ablation_text.terminal_lines(
        tabs, ablation_text.context_of(tabs), str(folder / files.REPORT)
    )


def verify_study(folder: Path, study) -> list[str]:
    """A study's folder: its first table and every other it holds, with their columns, finite;
    each figure its tables draw, decoding."""
    held = [t for i, t in enumerate(study.tables) if i == 0 or (folder / t.name).is_file()]
    for table in held:
        read_table(folder / table.name, table.columns)
    lines = [f"rmp {study.command}: {', '.join(t.name for t in held)}, with their columns, finite"]
    shown = [f"{stem}.{ext}" for stem in study.expected_figures(folder) for ext in ("png", "pdf")]
    for name in shown:
        _check_figure(folder / files.FIGURES / name)
    return lines + [f"figures: {', '.join(shown)}"]


def _check_figure(path: Path) -> None:
    """A figure that exists and decodes: PNG and GIF by Pillow, PDF by its header and trailer."""
    if not path.is_file() or path.stat().st_size == 0:
        raise UserError(f"missing or empty {path}")
    if path.suffix == ".pdf":
        data = path.read_bytes()
        if not data.startswith(b"%PDF-") or b"%%EOF" not in data[-1024:]:
            raise UserError(f"{path} is not a PDF")
        return
    from PIL import Image, UnidentifiedImageError

    try:
        with Image.open(path) as image:
            image.load()
    except (OSError, UnidentifiedImageError, SyntaxError) as exc:
        raise UserError(f"{path} does not decode as an image: {one_line(exc)}") from None
