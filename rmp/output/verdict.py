"""The paired ablation's verdict as text (COMPARE.md, REPORT.md's first screen, the terminal):
every sentence and number is read off the tables rmp.studies.compare computes."""

from __future__ import annotations

import re
from dataclasses import dataclass, field
from typing import Iterable

import pandas as pd

from rmp.control.laws import GAIN_KEYS

TITLES = {"exact": "the integral curve of X", "inexact": "the curve that is not integral for X"}
SHORT = {"exact": "integral curve", "inexact": "other curve"}
GAIN_WORDS = {
    "euclidean": "the paper's Euclidean gains",
    "preconditioned": "the paper's preconditioned gains",
    "configured": "the configured gains",
    "selected_euclidean": "the sweep's Euclidean gains",
    "selected_preconditioned": "the sweep's preconditioned gains",
}
LABELS = {  # measure -> (name in a sentence, how its difference is written)
    "pos_rms": ("the RMS position error", "mm"),
    "vel_rms": ("the RMS velocity error", "mm/s"),
    "pos_settled": ("the settled position error", "range"),
    "u2_l2": ("the effort ‖u‖²_L2", "percent"),
    "u2_peak": ("the peak ‖u‖²", "percent"),
    "success": ("the success test", "success"),
}
ROWS = {  # the table's measure names
    "pos_rms": "RMS position error",
    "vel_rms": "RMS velocity error",
    "pos_settled": "settled position error",
    "u2_l2": "effort ‖u‖²_L2",
    "u2_peak": "peak ‖u‖²",
    "success": "success test",
}
KIND_OF = {"pos_rms": "tracking", "vel_rms": "tracking", "pos_settled": "tracking"}
KIND_OF |= {"u2_l2": "effort", "u2_peak": "effort", "success": "success"}
WORDS = {"better": "better", "tie": "tied", "worse": "worse", "failed": "failed", "trade-off": "trade-off"}
WORDS |= {"unresolved": "unresolved", "negligible": "negligible"}


@dataclass(frozen=True)
class Context:
    """What the text needs of the settings: the band rule in words, the law's lambda, the
    tensors (the first leads), the transient's threshold, the fit window, and per experiment
    the paper's share of time with the lower error and its wording."""

    band: str
    practical: str
    lam: float
    tensors: tuple[str, ...]
    transient_tol: float
    fit_window: tuple[float, float]
    paper: dict = field(default_factory=dict)


def pct(x: float) -> str:
    return f"{100 * x:.0f} %"


def _lams(values: Iterable[float]) -> str:
    return ", ".join(f"{v:g}" for v in values)


BOTH = {
    frozenset({"selected_euclidean", "selected_preconditioned"}): "the sweep's gains for both laws",
    frozenset({"euclidean", "preconditioned"}): "the paper's gains for both laws",
}


def gains_text(label: str) -> str:
    """A gain set's label (``a+b`` when two share it) in words."""
    names = label.split("+")
    if len(names) == 1:
        return GAIN_WORDS.get(label, label)
    return BOTH.get(frozenset(names), " = ".join(GAIN_WORDS.get(n, n) for n in names))


def row_gains(row) -> str:
    return "(" + ", ".join(f"{row[k]:g}" for k in GAIN_KEYS) + ")"


def _size(x: float) -> str:
    """A magnitude with three significant digits, no exponent for everyday sizes."""
    return f"{x:.3g}" if 1e-3 <= abs(x) < 1e4 or x == 0 else f"{x:.2e}"


def change(name: str, row) -> str:
    """The change of measure ``name`` in a comparison's row, in words: 'lowers the RMS position
    error by 11.0 mm (9.1 %)', 'raises the effort ‖u‖²_L2 by 135 % (310 → 728)'."""
    label, how = LABELS[name]
    a, b, d = row["value"], row["base"], row["diff"]
    if how == "success":
        return (
            "passes the success test, which the λ = 0 flight fails"
            if d > 0
            else ("fails the success test, which the λ = 0 flight passes")
        )
    verb = "lowers" if d < 0 else "raises"
    if how == "range":
        digits = next((k for k in range(3, 8) if f"{a:.{k}g}" != f"{b:.{k}g}"), 8)
        return f"{verb} {label} from {b:.{digits}g} to {a:.{digits}g} m"
    if how == "percent":
        verb = "cuts" if d < 0 else "raises"
        return f"{verb} {label} by {_unsigned(100 * abs(d) / abs(b))} % ({_size(b)} → {_size(a)})"
    rel = f" ({100 * abs(d) / abs(b):.2g} %)" if b else ""
    return f"{verb} {label} by {1000 * abs(d):.2g} {how}{rel}"


def _join(parts: list[str]) -> str:
    return parts[0] if len(parts) == 1 else ", ".join(parts[:-1]) + " and " + parts[-1]


def sentence(v, rows: pd.DataFrame) -> str:
    """What the preconditioner does in one comparison (a row of compare_verdicts.csv) and why
    it says so: every clear difference, named; trade-offs as trade-offs; a lost success test as
    worse; real differences within the practical threshold as negligible; ties as ties."""
    title = TITLES.get(v["experiment"], v["experiment"])
    where = f"At λ = {v['lam']:g} on {title}, with {gains_text(v['gain_set'])} {row_gains(v)}"
    if v["outcome"] == "failed":
        sides = [
            f"the {who} flight " + (f"{status} ({message})" if status != "ok" else "reaches the end")
            for who, status, message in (
                ("preconditioned", v["status"], v.get("message", "")),
                ("λ = 0", v["base_status"], v.get("base_message", "")),
            )
        ]
        return f"{where}, {_join(sides)}: no comparison over the whole flight."
    if v["outcome"] == "unresolved":
        return (
            f"{where}, the flights at the finer control rate end otherwise (preconditioned "
            f"{v['status_fine']}, λ = 0 {v['base_status_fine']}): the numerical error cannot be measured, "
            "so the comparison is unresolved."
        )
    by = rows.set_index("measure")

    def changes(verdict: str) -> list[str]:
        return [change(n, by.loc[n]) for n in LABELS if n in by.index and by.loc[n, "verdict"] == verdict]

    good, bad, small = changes("better"), changes("worse"), changes("negligible")
    if not good and not bad:
        if small:
            return f"{where}, the preconditioner {_join(small)}: real but negligible (compare.practical)."
        return f"{where}, the preconditioner ties on every measure."
    clear = {KIND_OF[n] for n in by.index if by.loc[n, "verdict"] in ("better", "worse")}
    faint = {KIND_OF[n] for n in by.index if by.loc[n, "verdict"] == "negligible"}
    same = [
        f"{'negligibly changed' if k in faint else 'unchanged'} {k}"
        for k in ("tracking", "effort")
        if k not in clear
    ]
    text = f"{where}, the preconditioner "
    if good and bad:
        lost = v["outcome"] == "worse"
        text += f"{_join(good)}, but {_join(bad)}: " + (
            "worse, as it loses the success test" if lost else "a trade-off"
        )
    else:
        text += _join(good or bad)
    text += f", at {' and '.join(same)}" if same else ""
    return text + (f"; it {_join(small)}, real but negligible" if small else "") + "."


def summary_table(verdicts: pd.DataFrame, paired: pd.DataFrame, tensor: str) -> str:
    """λ × experiment × measure: in each cell how many gain sets the preconditioner is better,
    tied, worse or failed for (whole flight, ``tensor``), and the comparisons' outcomes."""
    whole = paired[(paired["segment"] == "all") & (paired["tensor"] == tensor)]
    mine = verdicts[verdicts["tensor"] == tensor]
    lams = sorted(mine["lam"].unique())
    head = "| experiment | measure | " + " | ".join(f"λ = {v:g}" for v in lams) + " |"
    lines = [head, "|" + "---|" * (2 + len(lams))]
    for e, part in mine.groupby("experiment", sort=False):
        for name, label in ROWS.items():
            cells = [
                _counts(
                    whole[(whole["experiment"] == e) & (whole["lam"] == v) & (whole["measure"] == name)][
                        "verdict"
                    ]
                )
                for v in lams
            ]
            lines.append(f"| {SHORT.get(e, e)} | {label} | " + " | ".join(cells) + " |")
        cells = [_counts(part[part["lam"] == v]["outcome"]) for v in lams]
        lines.append(f"| {SHORT.get(e, e)} | **outcome** | " + " | ".join(f"**{c}**" for c in cells) + " |")
    return "\n".join(lines)


def _counts(values: pd.Series) -> str:
    """'tied' when every gain set ties, else 'better 2, tied 2' (in a fixed order)."""
    found = values.value_counts()
    if len(found) == 1:
        return f"{WORDS[found.index[0]]} ({found.iloc[0]})" if found.iloc[0] > 1 else WORDS[found.index[0]]
    order = ("better", "trade-off", "negligible", "tie", "worse", "failed", "unresolved")
    return ", ".join(f"{WORDS[k]} {found[k]}" for k in order if k in found)


def when(verdicts: pd.DataFrame, paired: pd.DataFrame, tensor: str) -> list[str]:
    """One line per comparison (``tensor``) that does not tie on every measure, grouped by
    experiment; the tied ones summarised by their lambdas."""
    whole = paired[(paired["segment"] == "all") & (paired["tensor"] == tensor)]
    lines = []
    for e, part in verdicts[verdicts["tensor"] == tensor].groupby("experiment", sort=False):
        lines.append(f"- On {TITLES.get(e, e)} (`{e}`):")
        for _, v in part.iterrows():
            if v["outcome"] != "tie":
                rows = whole[
                    (whole["experiment"] == e)
                    & (whole["gain_set"] == v["gain_set"])
                    & (whole["lam"] == v["lam"])
                ]
                lines.append(f"  - {sentence(v, rows)}")
        bits = []
        for lam, g in part.groupby("lam"):
            tied = g[g["outcome"] == "tie"]
            if len(tied) == len(g):
                bits.append(f"at λ = {lam:g} for every gain set")
            elif len(tied):
                bits.append(f"at λ = {lam:g} with {_join([gains_text(x) for x in tied['gain_set']])}")
        if bits:
            lines.append(f"  - Every measure ties {'; '.join(bits)}.")
    return lines


def lead(ctx: Context) -> str:
    return (
        "**Verdict.** Each gain set is flown with the preconditioner at λ and without it (λ = 0), "
        "everything else equal, and every measure the paper uses is compared: tracking (RMS position "
        "and velocity error, the settled position error) and effort (‖u‖²_L2, its peak), and the "
        f"success test. The band of each difference: {ctx.band}. "
        + (f"{ctx.practical[:1].upper()}{ctx.practical[1:]}; " if ctx.practical else "")
        + "a flight that loses the success test its λ = 0 twin passes is worse, whatever else improves."
    )


WIDTH = 100  # the summary's lines, for a terminal of 100 columns
HELPS = ("both", "tracking", "effort")


def summary(verdicts: pd.DataFrame, paired: pd.DataFrame, tensors: tuple[str, ...], where: str) -> list[str]:
    """The one-minute answer, at most 8 lines of at most WIDTH characters: per plant and
    experiment (first tensor) how many comparisons the preconditioner helps, trades, hurts,
    changes negligibly or ties and from which λ it fails; where the RMS position error and the
    effort are clearly lower or higher, with the range of their relative changes; the other
    tensors' failures; where the rest is."""
    first = tensors[0]
    mine = verdicts[verdicts["tensor"] == first]
    plants = list(dict.fromkeys(mine["plant"])) if "plant" in mine else []
    about = ", ".join(
        [
            *plants[:1] * (len(plants) == 1),
            f"{first} tensor",
            f"{_band_word(paired)} band",
            _practical(paired),
        ]
    )
    lines = [_fit([f"Summary: λ vs λ = 0 at equal gains ({about}):"])]
    whole = paired[(paired["segment"] == "all") & (paired["tensor"] == first)]
    for key, part in mine.groupby(["plant", "experiment"] if len(plants) > 1 else ["experiment"], sort=False):
        key = key if isinstance(key, tuple) else (key,)
        name = ", ".join([*key[:-1], SHORT.get(key[-1], key[-1])])
        at = whole[whole["experiment"] == key[-1]].merge(part[["gain_set", "lam"]], on=["gain_set", "lam"])
        title = f"{name} ({part['gain_set'].nunique()} gain sets × λ {_span(part['lam'])}): "
        lines.append(_fit([title, _outcomes(part), _fails(part)]))
        for measure, label in (("pos_rms", "RMS position error"), ("u2_l2", "effort ‖u‖²_L2")):
            lines.append(_fit([f"  {label}: ", *_measure_parts(at[at["measure"] == measure])]))
    others = []
    for t in tensors[1:]:
        part = verdicts[verdicts["tensor"] == t]
        fails = {
            SHORT.get(e, e): _fails(g).split(" (")[0][2:] or "never fails"
            for e, g in part.groupby("experiment", sort=False)
        }
        said = set(fails.values())
        text = (
            f"{said.pop()} on every experiment"
            if len(said) == 1
            else ", ".join(f"{k} {v}" for k, v in fails.items())
        )
        others.append(f"{t} tensor: {text}; ")
    lines.append(_fit([*others, f"details: {where}"]))
    return lines if len(lines) <= 8 else lines[:7] + lines[-1:]


def _band_word(paired: pd.DataFrame) -> str:
    """The band's name as the tables record it."""
    return str(paired["band_rule"].iloc[0]) if "band_rule" in paired and len(paired) else "measured"


def _practical(paired: pd.DataFrame) -> str:
    """'negligible below 1 %': the practical threshold as the tables record it."""
    if "practical" not in paired or not len(paired):
        return "no practical threshold"
    return f"negligible < {100 * float(paired['practical'].iloc[0]):g} %"


def _span(lams) -> str:
    values = sorted(set(map(float, lams)))
    return f"{values[0]:g}" if len(values) == 1 else f"{values[0]:g}–{values[-1]:g}"


def _fit(parts: list[str]) -> str:
    """The parts joined; while the line is longer than WIDTH, the parenthesised sizes dropped
    from the last part on, then the leading parts."""
    parts = [p for p in parts if p]
    line = "".join(parts)
    k = len(parts) - 1
    while len(line) > WIDTH and k >= 0:
        parts[k] = re.sub(r" \([^()]*\)", "", parts[k])
        line, k = "".join(parts), k - 1
    while len(line) > WIDTH and len(parts) > 1:  # then the leading parts, the last (a path) kept
        parts = parts[1:]
        line = "".join(parts)
    return line


def _outcomes(part: pd.DataFrame) -> str:
    """'helps 3, trades 9, hurts 2' over one experiment's comparisons (their ``category``:
    better in a kind and worse in none, better in one kind and worse in another, worse only,
    tied on every measure, unresolved), the empty ones left out."""
    cats = part["category"]
    counts = {
        "helps": int(cats.isin(HELPS).sum()),
        "trades": int((cats == "trade-off").sum()),
        "hurts": int((cats == "worse").sum()),
        "negligible": int((cats == "negligible").sum()),
        "ties": int((cats == "tie").sum()),
        "unresolved": int((cats == "unresolved").sum()),
    }
    return ", ".join(f"{k} {v}" for k, v in counts.items() if v) or "no comparison flew"


def _fails(part: pd.DataFrame) -> str:
    """'; fails from λ = 5 (1 of 3 gain sets; 3 of 3 at λ = 10)': where the preconditioned flight
    stops early or loses the success test its λ = 0 twin passes, or '' where it never does."""
    lost = (part["outcome"] == "failed") | (part["success"] == "worse")
    if not lost.any():
        return ""
    sets = part["gain_set"].nunique()
    by = part[lost].groupby("lam")["gain_set"].nunique()
    text = f"; fails from λ = {by.index[0]:g} ({by.iloc[0]} of {sets} gain sets"
    if len(by) > 1:
        text += f"; {by.iloc[-1]} of {sets} at λ = {by.index[-1]:g}"
    return text + ")"


def _measure_parts(rows: pd.DataFrame) -> list[str]:
    """'lower 8 (λ 0.5–10, -87 … -0.54 %), higher 2 (λ 0.5, 1, +8.1 … +14 %), tied 5': one
    measure's comparisons by verdict, with their λs and the range of the relative change."""
    bits = []
    for verdict, word in (("better", "lower"), ("worse", "higher")):
        hit = rows[rows["verdict"] == verdict]
        if len(hit):
            low, high = (signed(100 * x) for x in (hit["rel_diff"].min(), hit["rel_diff"].max()))
            size = low if low == high else f"{low} … {high}"
            bits.append(f"{word} {len(hit)} (λ {_lams_of(hit['lam'], rows['lam'])}, {size} %)")
    rest = [
        f"{word} {n}"
        for word, n in (
            ("negligible", (rows["verdict"] == "negligible").sum()),
            ("tied", (rows["verdict"] == "tie").sum()),
        )
        if n
    ]
    return [", ".join(bits + rest) or "no comparison flew"]


def _lams_of(lams, flown) -> str:
    """The λs of some comparisons among the λs ``flown``: runs of three or more consecutive ones
    as '0.5–2', the rest listed: '0.5–2, 10'."""
    order = sorted(set(map(float, flown)))
    index = sorted({order.index(float(v)) for v in lams})
    runs, start = [], 0
    for k in range(1, len(index) + 1):
        if k == len(index) or index[k] != index[k - 1] + 1:
            run = [order[i] for i in index[start:k]]
            runs.append(f"{run[0]:g}–{run[-1]:g}" if len(run) > 2 else _lams(run))
            start = k
    return ", ".join(runs)


def by_lambda(part: pd.DataFrame) -> str:
    """'λ = 0.5, 1, 2: tied on every measure | λ = 5: better 1, trade-off 1' for one experiment's
    comparisons."""
    parts, tied = [], []
    for lam, g in part.groupby("lam"):
        if (g["outcome"] == "tie").all():
            tied.append(float(lam))
            continue
        parts.append(f"λ = {lam:g}: {_counts(g['outcome'])}")
    return " | ".join(([f"λ = {_lams(tied)}: tied on every measure"] if tied else []) + parts)


def signed(x: float) -> str:
    """+135, -0.71, +0.085: two significant digits, no exponent."""
    return f"{x:+.0f}" if abs(x) >= 10 else f"{x:+.2g}" if abs(x) >= 1e-3 else f"{x:+.1e}"


def _unsigned(x: float) -> str:
    """135, 0.71, 0.0031: :func:`signed` without the sign (a change beyond its band never reads 0)."""
    return signed(x)[1:]


def mm(x: float) -> str:
    return f"{1000 * x:+.2f} mm"
