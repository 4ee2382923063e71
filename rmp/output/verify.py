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
from rmp.output import ablation_text, files, verdict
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
TEXTS = ("experiment", "gain_set", "tensor", "plant", "status", "base_status", "band_rule")
ABLATION = {  # name: (number columns, finite; text columns)
    files.COMPARE_FILES["paired"]: (
        ("lam", "base", "value", "diff", "band"),
        (*TEXTS, "segment", "measure", "verdict", "rel_diff", "share_better", "share_tie", "share_worse"),
    ),
    files.COMPARE_FILES["verdicts"]: (
        ("lam",),
        (*TEXTS, "tracking", "effort", "success", "outcome", "category"),
    ),
    files.COMPARE_FILES["runs"]: (("lam", "pos_rms", "u2_l2", "slow_rate"), TEXTS[:3] + ("status",)),
    files.COMPARE_FILES["protocol"]: (
        ("lam", "lower_fraction", "better", "tie", "worse"),
        ("experiment", "precond_gains", "euclid_gains", "status"),
    ),
    files.COMPARE_FILES["why"]: (
        ("kq", "kv", "slow_rate", "added_damping_min", "added_damping_max"),
        ("experiment", "gain_set"),
    ),
}
PROTOCOL_ORDER = [(e, g) for e in ("exact", "inexact") for g in ("selected gains", "paper's gains")]
PROTOCOL_GAINS = {
    "selected gains": ("selected_preconditioned", Path()),
    "paper's gains": ("preconditioned", files.PAPER_GAINS),
}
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
    the figures, every file's sha256 in manifest.json and no file it does not list, REPORT.md's
    and COMPARE.md's numbers as their tables give them, the verdict."""
    for name, columns in SCHEMA.items():
        read_table(folder / files.DATA / name, columns)
    lines = [f"data: {len(SCHEMA)} CSVs of the paper's figures, with their columns, finite"]
    tabs = {
        key: read_table(folder / name, *ABLATION[name][:1], texts=ABLATION[name][1])
        for key, name in files.COMPARE_FILES.items()
    }
    lines.append(f"ablation: {', '.join(ABLATION)}, with their columns, finite")
    for name in FIGURES:
        _check_figure(folder / files.FIGURES / name)
    lines += [f"figures: {', '.join(FIGURES)}", _check_manifest(folder)]
    found = _check_protocol(folder, tabs["protocol"])
    lines.append(
        "REPORT.md: the paper's protocol, preconditioned lower position error / tied within the band: "
        + ", ".join(f"{e} {g} {a} % / {b} %" for (e, g), (a, b) in zip(PROTOCOL_ORDER, found))
    )
    lines.append(_check_verdict(folder, tabs))
    return lines + ablation_text.terminal_lines(
        tabs, ablation_text.context_of(tabs), str(folder / files.REPORT)
    )


def _check_manifest(folder: Path) -> str:
    """Every file's sha256 matches manifest.json, which lists every file of the folder."""
    manifest_path = folder / files.MANIFEST
    try:
        manifest = json.loads(manifest_path.read_text())
        hashes, others = manifest.get("csv_sha256"), manifest.get("file_sha256")
    except (OSError, ValueError, AttributeError, TypeError, RecursionError) as exc:
        raise UserError(f"{manifest_path} is missing or malformed: {one_line(exc)}") from None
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
    extra = [str(p.relative_to(folder)) for p in files.manifested(folder)]
    extra = [rel for rel in extra if rel not in hashes and rel not in others]
    if extra:
        raise UserError(
            f"{folder} holds {len(extra)} file(s) that {manifest_path} does not list, e.g. {extra[0]}: "
            "rmp verify vouches only for what rmp reproduce wrote; remove them"
        )
    return f"manifest.json: {len(hashes)} CSV and {len(others)} other files' sha256 match, no other file"


def _read_text(path: Path) -> str:
    try:
        return path.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as exc:
        raise UserError(f"{path}: {one_line(exc)}") from None


def _check_protocol(folder: Path, protocol: pd.DataFrame) -> list[tuple[str, str]]:
    """REPORT.md's four shares of time with the lower position error and their ties, as the
    runs' summaries and compare_protocol.csv give them."""
    report = folder / files.REPORT
    text = _read_text(report)
    head = text.split("## The paper's protocol")[0]
    if "**Verdict.**" not in head or "| experiment | measure |" not in head:
        raise UserError(f"{report} does not open with the paired ablation's verdict and its table")
    found = SHARE.findall(text)
    if len(found) != 4:
        raise UserError(
            f"{report} lacks the four fractions of time with the lower position error and their tie "
            "shares (2 experiments x selected and paper gains)"
        )
    lam = float(ablation_text.context_of({"verdicts": protocol.assign(tensor=""), "protocol": protocol}).lam)
    for (e, g), said in zip(PROTOCOL_ORDER, found):
        label, sub = PROTOCOL_GAINS[g]
        path = folder / sub / files.experiment_summary(e)
        try:
            lower = json.loads(_read_text(path))["comparison"]["preconditioned"]["pos_err_lower_fraction"]
            at = (
                (protocol["experiment"] == e)
                & (protocol["precond_gains"] == label)
                & (protocol["lam"] == lam)
            )
            shares = (f"{100 * float(lower):.0f}", f"{100 * float(protocol[at]['tie'].iloc[0]):.0f}")
        except (ValueError, KeyError, TypeError, IndexError, RecursionError) as exc:
            raise UserError(
                f"{path} or compare_protocol.csv lacks the share of {e}, {g}: {one_line(exc)}"
            ) from None
        if shares != said:
            raise UserError(
                f"{report} says {said[0]} % lower / {said[1]} % tied for {e} with the {g}; its tables "
                f"({path.relative_to(folder)}, compare_protocol.csv) give {shares[0]} % / {shares[1]} %"
            )
    return found


def _check_verdict(folder: Path, tabs: dict[str, pd.DataFrame]) -> str:
    """REPORT.md's and COMPARE.md's one-minute answer, verdict table and sentences, written again
    from compare_verdicts.csv and compare_paired.csv by the functions that wrote them."""
    ctx = ablation_text.context_of(tabs)
    first = ctx.tensors[0]
    try:
        blocks = {
            "one-minute answer": ablation_text.in_a_minute(tabs, ctx),
            "verdict table": [verdict.summary_table(tabs["verdicts"], tabs["paired"], first)],
            "sentences on when it helps": verdict.when(tabs["verdicts"], tabs["paired"], first),
        }
    except (KeyError, ValueError, TypeError, IndexError) as exc:
        raise UserError(
            f"{folder}: compare_verdicts.csv or compare_paired.csv is damaged: {one_line(exc)}"
        ) from None
    for name in (files.REPORT, files.COMPARE_MD):
        text = _read_text(folder / name)
        for what, block in blocks.items():
            if "\n".join(block) not in text:
                raise UserError(
                    f"{folder / name}: its {what} is not what compare_verdicts.csv and compare_paired.csv "
                    "say (rmp verify writes it again from them)"
                )
    return f"REPORT.md, COMPARE.md: the {', '.join(blocks)}, as the tables give them"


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
