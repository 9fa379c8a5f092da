"""The parasitic-thrust study in ``report.md``: its table, the scatter plot of ΔE against the
angle error (one marker per controller) and the section that puts them together with the
generated sentence (:func:`sim.study.parasitic.study.study_sentence`)."""

from __future__ import annotations

from pathlib import Path

from matplotlib.figure import Figure

from ocp.registry import color, label

from ...io import save_figure
from ..tables import fmt, markdown_table

#: One marker per controller in the scatter plot (others: ``"o"``).
MARKERS = {"mbpid": "s", "bs": "^", "lmpc": "o", "lmpc+qp": "D", "bs-paper": "v"}


def study_table(section: dict) -> str:
    """One row per (regime, controller): the angle error, ΔE, ΔG, ΔPI and E off."""
    header = ["regime", "controller", "mean abs(φ_des − φ) [°]", "> 30° [% of time]", "ΔE [%]",
              "ΔG [%]", "ΔPI [%]", "E off [MJ]", "on thrust bound [%]", "note"]
    rows = []
    for e in section["runs"]:
        note = "" if e["status"] == "ok" else f"{e['status']}: {'; '.join(e['errors'])[:120]}"
        e_off = None if e["E_off"] is None else e["E_off"] / 1e6
        rows.append([e["regime"], label(e["controller"]), fmt(e["angle_error_mean_deg"], ".2f"),
                     fmt(e["angle_error_above_30deg_pct"], ".2f"), fmt(e["dE_pct"], "+.2f"),
                     fmt(e["dG_pct"], "+.2f"), fmt(e["dPI_pct"], "+.2f"), fmt(e_off, ".4g"),
                     fmt(e["thrust_on_bound_pct"], ".1f"), note.replace("|", "/")])
    return markdown_table(header, rows)


def regimes_table(section: dict) -> str:
    """Per regime: what it changes and which of the paper's claims hold in it."""
    mark = {True: "yes", False: "no", None: "—"}
    rows = []
    for name, r in section["regimes"].items():
        big = r["largest_saving"]
        rows.append([name, r["description"], mark[r["every_saves"]], mark[r["bs_saves_most"]],
                     ", ".join(label(c) for c in r["significant"]) or "none",
                     "—" if big is None else f"{label(big['controller'])} {big['dE_pct']:+.2f} %"])
    return markdown_table(["regime", "what changes", "every controller saves",
                           "BS saves most", f"≥ {section['threshold_significant_pct']:g} % saving",
                           "largest saving"], rows)


def plot_scatter(section: dict, path: str | Path | None = None) -> Figure:
    """ΔE [%] against the mean angle error and against the share of time above 30°, one
    marker (and colour) per controller."""
    fig = Figure(figsize=(11, 4.5))
    axes = fig.subplots(1, 2, sharey=True)
    runs = [e for e in section["runs"] if e["dE_pct"] is not None]
    for ax, key, xlabel in ((axes[0], "angle_error_mean_deg", "mean |φ_des − φ| [deg]"),
                            (axes[1], "angle_error_above_30deg_pct",
                             "time with |φ_des − φ| > 30° [%]")):
        for c in dict.fromkeys(e["controller"] for e in runs):
            pts = [(e[key], e["dE_pct"]) for e in runs if e["controller"] == c and e[key] is not None]
            if pts:
                ax.scatter(*zip(*pts, strict=True), marker=MARKERS.get(c, "o"), color=color(c),
                           label=label(c), s=40, alpha=0.85)
        ax.axhline(0.0, color="k", lw=0.8)
        ax.axhline(-section["threshold_significant_pct"], color="gray", ls="--", lw=0.8,
                   label=f"significant (−{section['threshold_significant_pct']:g} %)")
        ax.set(xlabel=xlabel)
        ax.grid(True)
    axes[0].set(ylabel="ΔE with the reduction on [%]",
                title="parasitic-thrust reduction: saving against angle error")
    axes[0].legend(fontsize=8)
    fig.tight_layout()
    return save_figure(fig, path)


def study_section(section: dict, figure: str | None = None) -> list[str]:
    """The report's lines of the study."""
    cfg = section["config"]
    lines = ["## Parasitic-thrust study: where the reduction of eq. (11) saves energy", "",
             "Each regime runs every controller twice on the same seeded sea, with the reduction "
             "on and off; ΔX = (X_on − X_off)/X_off. The angle error is that of the run with "
             f"the reduction on. Runs of {cfg['t_final_s']:g} s, except Task A's (the "
             "campaign's own runs). \"Significant\" is a saving of at least "
             f"{section['threshold_significant_pct']:g} % of E: the paper gives no number; 5 % "
             "is five times the largest change the reduction makes where the jets sit still.", "",
             f"**{section['sentence']}**", "", regimes_table(section), "", study_table(section), ""]
    if figure:
        lines += [f"![ΔE against the angle error]({figure})", ""]
    return lines


__all__ = ["plot_scatter", "regimes_table", "study_section", "study_table"]
