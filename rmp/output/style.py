"""The one place rmp's figures get their style: a Figure of its own (never pyplot's), the
units a quantity is labelled with, legends beside the data, and the finish every figure gets
before it is saved (rmp.output.figure_lint checks what it guarantees)."""

from __future__ import annotations

import numpy as np
from matplotlib.figure import Figure

from rmp.output.figure_lint import FLAT


def finish(fig: Figure) -> Figure:
    """rmp's figure style, once everything is drawn: each tick says its value (no offset or
    multiplier), and a linear axis spans at least FLAT of its largest magnitude (a flat
    quantity is drawn flat)."""
    from matplotlib.ticker import ScalarFormatter

    for ax in fig.axes:
        for axis in (ax.xaxis, ax.yaxis) + ((ax.zaxis,) if hasattr(ax, "zaxis") else ()):
            formatter = axis.get_major_formatter()
            if isinstance(formatter, ScalarFormatter):
                formatter.set_useOffset(False)
                formatter.set_powerlimits((-6, 6))
        if hasattr(ax, "_colorbar") or hasattr(ax, "zaxis"):
            continue
        for get, put, scale in (
            (ax.get_xlim, ax.set_xlim, ax.get_xscale),
            (ax.get_ylim, ax.set_ylim, ax.get_yscale),
        ):
            lo, hi = get()
            size = max(abs(lo), abs(hi))
            if scale() == "linear" and 0 < abs(hi - lo) < FLAT * size:
                mid = (lo + hi) / 2  # the span s = FLAT (|mid| + s/2), a little more
                half = np.sign(hi - lo) * 1.001 * FLAT * abs(mid) / (2 - FLAT)
                put(mid - half, mid + half)
    return fig


def legend_beside(ax, fontsize: float = 8, **options):
    """``ax``'s legend to its right, outside the data (constrained layout makes room)."""
    return ax.legend(loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize=fontsize, **options)


def subplots(nrows: int = 1, ncols: int = 1, *, squeeze: bool = True, width_ratios=None, **figure) -> tuple:
    """(figure, axes) as pyplot.subplots gives them, on a Figure of its own: rmp's figures never
    touch pyplot's global state (a notebook's current figure, a worker's memory)."""
    fig = Figure(**figure)
    return fig, fig.subplots(nrows, ncols, squeeze=squeeze, width_ratios=width_ratios)


def quantity_units(plant: str = "ideal", torque_input: str = "moment") -> dict[str, str]:
    """The unit, in brackets, of each quantity a figure draws (docs/outputs.md): the ideal body
    is mass-normalised (Section IV-B), so its thrust is per unit mass; a vehicle's thrust (plant
    multirotor or rotorpy) is in N (docs/vehicle.md); the effort ∫ f² + ‖τ‖² dt mixes both."""
    thrust = "N" if plant in ("multirotor", "rotorpy") else "m/s²"
    moment = torque_input != "acceleration"
    torque = "N m" if moment else "rad/s²"
    thrust_words = "the vehicle's thrust" if thrust == "N" else "per unit mass"
    return {
        "pos_err": "[m]",
        "vel_err": "[m/s]",
        "u_norm": f"[{torque}]" + ("" if moment else " (the torque input is an angular acceleration)"),
        "f": f"[{thrust}] ({thrust_words})",
        "effort": f"[({thrust})² s + ({torque})² s]",
        "objective": f"[({thrust})² s + ({torque})² s; the max term without s]",
        "kR": "[N m]" if moment else "[rad/s²]",
        "kq": "[1/s²]",
        "kv": "[1/s]",
        "kOmega": "[N m s]" if moment else "[1/s]",
        "lam": "[1]",
    }


def units_of(cfg: dict) -> dict[str, str]:
    """:func:`quantity_units` under a plain config (the ideal body's where it has none)."""
    torque = (cfg.get("body") or {}).get("torque_input", "moment")
    return quantity_units(str((cfg.get("plant") or {}).get("kind", "ideal")), str(torque))
