"""The claims x readings (or claims x worlds) matrix: cells, CSV, Markdown, HTML and figure.
"""

from __future__ import annotations

import csv
import html
import math
import textwrap
from pathlib import Path
from typing import Any

from robotsim.files import atomic_path
from scenarios.analysis.figures import DARK, pyplot, save_figure
from scenarios.analysis.verdict import Outcome

#: The claims of the matrix, in the report's order (outcome names).
CLAIMS = ("fig3", "fig4", "fig5", "fig6", "table1", "fig7", "fig8")


def matrix_cell(o: Outcome) -> dict[str, Any]:
    """An outcome as one cell of the matrix: whether its claim holds, and its key numbers."""
    return {
        "holds": o.holds,
        "checks": [{"claim": c.claim, "holds": c.holds} for c in o.checks],
        "keys": o.keys,
    }


def not_applicable(analogue: dict[str, Any] | None = None) -> dict[str, Any]:
    """A cell whose claim cannot act under this row (Fig. 8 under an arbitrator that never
    reads kappa_modb_pos), with the cell of its analogue, if one was run."""
    return {"holds": None, "applicable": False, "checks": [], "keys": [], "analogue": analogue}


def lever_text(lever: dict[str, Any]) -> str:
    """An analogue's lever as text: ``b_alpha = 2``."""
    return ", ".join(f"{k} = {v:g}" if isinstance(v, float | int) else f"{k} = {v}"
                     for k, v in lever.items())  # fmt: skip


def key_text(k: dict[str, Any], label: bool = True) -> str:
    """A key number as text: ``label +m [+lo, +hi]`` (without the label when ``label`` is false)."""
    m, lo, hi = k["mean"], k["low"], k["high"]
    name = f"{k['label']} " if label else ""
    if "share" in k["label"]:
        return f"{name}{m:+.0%} [{lo:+.0%}, {hi:+.0%}]"
    digits = 1 if "steps" in k["label"] else 3
    if math.isnan(lo):
        return f"{name}{m:+.{digits}f}"
    return f"{name}{m:+.{digits}f} [{lo:+.{digits}f}, {hi:+.{digits}f}]"


def write_matrix_csv(
    path: Path, matrix: dict[str, Any], rows: str = "readings", header: str = "reading"
) -> None:
    """The matrix as a tidy CSV: one row per (row, claim) cell and key number."""
    with atomic_path(path) as tmp, tmp.open("w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow([header, "claim", "holds", "key", "mean", "ci_low", "ci_high"])
        for r in matrix[rows]:
            for claim in matrix["claims"]:
                cell = matrix["cells"][r["name"]].get(claim)
                if cell is None:
                    continue
                if cell.get("applicable", True) is False:
                    w.writerow([r["name"], claim, "n/a", "", "", "", ""])
                    a = cell.get("analogue")
                    for k in (a or {}).get("keys", []):
                        w.writerow([r["name"], f"{claim} analogue ({lever_text(a['lever'])})",
                                    a["holds"], k["label"], k["mean"], k["low"], k["high"]])  # fmt: skip
                    continue
                for k in cell["keys"] or [{"label": "", "mean": "", "low": "", "high": ""}]:
                    w.writerow(
                        [
                            r["name"],
                            claim,
                            cell["holds"],
                            k["label"],
                            k["mean"],
                            k["low"],
                            k["high"],
                        ]
                    )


TITLES = {
    "fig3": "Fig. 3: each system learns alone",
    "fig4": "Fig. 4: Pavlovian helps early, costs late",
    "fig5": "Fig. 5: planner helps early, costs late",
    "fig6": "Fig. 6: three systems vs Pavlovian + model-free",
    "table1": "Table I: early gain of the planner",
    "fig7": "Fig. 7: control passes to model-free",
    "fig8": "Fig. 8: healthy prey stops avoiding sooner",
}


def reading_title(r: dict[str, Any]) -> str:
    """A reading's name, marked ``(paper)`` or ``(not the paper's)``."""
    return r["name"] + (
        " (the defaults)" if r["paper"] else " (not the paper's)" if r["not_paper"] else ""
    )


def cell_text(c: dict[str, Any] | None) -> str:
    """``holds`` / ``no`` and the first key number with its 95% interval."""
    if c is None:
        return "-"
    if c.get("applicable", True) is False:
        a = c.get("analogue")
        if a is None:
            return "n/a"
        return f"n/a; analogue ({lever_text(a.get('lever', {}))} for OCD): {cell_text(a)}"
    word = "holds" if c["holds"] else "no"
    return f"{word} {key_text(c['keys'][0], label=False)}" if c["keys"] else word


def matrix_markdown(matrix: dict[str, Any], rows: str = "readings", header: str = "reading") -> str:
    """The matrix as a Markdown table: a row per entry of ``matrix[rows]`` (readings, or
    the worlds of the physics study), a column per claim."""
    claims = matrix["claims"]
    lines = [
        f"| {header} | " + " | ".join(TITLES.get(c, c) for c in claims) + " |",
        "|---|" + "---|" * len(claims),
    ]
    for r in matrix[rows]:
        cells = [cell_text(matrix["cells"][r["name"]].get(c)) for c in claims]
        name = reading_title(r) if "paper" in r else r["name"]
        lines.append(f"| {name} | " + " | ".join(cells) + " |")
    lines.append("")
    lines.append("Key numbers: " + "; ".join(
        f"{TITLES.get(c, c)}: {KEY_MEANING[c]}" for c in claims))  # fmt: skip
    if any(cell.get("applicable", True) is False for cells in matrix["cells"].values()
           for cell in cells.values()):  # fmt: skip
        lines.append("")
        lines.append(NOT_APPLICABLE)
    return "\n".join(lines) + "\n"


#: What an "n/a" cell means (said under every matrix that has one).
NOT_APPLICABLE = (
    "n/a: the claim's lever is not read under this row (Fig. 8 raises kappa_modb_pos, Eq. 5's "
    "threshold, which the reliability arbitrator never reads: its healthy and \"OCD\" prey are "
    "one run). Analogue: Fig. 8's protocol and verdict code with the \"OCD\" prey given the "
    "named parameter of this arbitrator instead."
)


KEY_MEANING = {
    "fig3": "model-free alone, mean fear per step of the last minus the first 10% of episodes",
    "fig4": "Pavlovian + model-free minus model-free, first 1000 episodes",
    "fig5": "model-free + model-based minus model-free, first 1000 episodes",
    "fig6": "three systems minus Pavlovian + model-free, first 1000 episodes",
    "table1": "the gain for e = 100",
    "fig7": "model-free share of steps, last minus first 10%",
    "fig8": "steps to escape after the reversal, healthy minus OCD",
}


def plot_matrix(
    matrix: dict[str, Any], path: Path,
    title: str = "Which claims hold under which reading (green: holds; number: the first key figure)",
) -> None:  # fmt: skip
    """Claims x readings, green where the claim holds, each cell's first key number in it."""
    plt = pyplot()
    readings = matrix["readings"]
    claims = matrix["claims"]
    fig, ax = plt.subplots(figsize=(1.25 * len(readings) + 2.6, 0.62 * len(claims) + 1.6))
    for i, claim in enumerate(claims):
        for j, r in enumerate(readings):
            c = matrix["cells"][r["name"]].get(claim)
            na = c is not None and c.get("applicable", True) is False
            colour = "#eeeeee" if c is None or na else ("#b7e1b5" if c["holds"] else "#f4b6b6")
            ax.add_patch(plt.Rectangle((j, i), 1, 1, color=colour, ec="white", lw=2))
            if na:
                ax.text(j + 0.5, i + 0.5, "n/a", ha="center", va="center", fontsize=7, color="#666666")
            elif c is not None and c["keys"]:
                k = c["keys"][0]
                text = f"{k['mean']:+.0%}" if "share" in k["label"] else (
                    f"{k['mean']:+.1f}" if "steps" in k["label"] else f"{k['mean']:+.2f}")  # fmt: skip
                ax.text(j + 0.5, i + 0.5, text, ha="center", va="center", fontsize=7)
    ax.set_xlim(0, len(readings))
    ax.set_ylim(len(claims), 0)
    ax.set_xticks([j + 0.5 for j in range(len(readings))])
    ax.set_xticklabels(
        [r["name"] + ("\n(defaults)" if r["paper"] else "\n(not paper)" if r["not_paper"] else "")
         for r in readings], rotation=40, ha="right", fontsize=7,
    )  # fmt: skip
    ax.set_yticks([i + 0.5 for i in range(len(claims))])
    ax.set_yticklabels([TITLES.get(c, c) for c in claims], fontsize=7)
    ax.tick_params(length=0)
    ax.grid(False)
    ax.set_title(textwrap.fill(title, 90), fontsize=8, color=DARK)
    if any(c.get("applicable", True) is False for cells in matrix["cells"].values()
           for c in cells.values()):  # fmt: skip
        fig.text(0.01, 0.005, "n/a: the claim's lever is not read under that row (Fig. 8's "
                 "kappa_modb_pos under the reliability arbitrator); its analogue is in the "
                 "table", fontsize=6, color="#666666")  # fmt: skip
    fig.tight_layout(rect=(0, 0.03, 1, 1))

    save_figure(fig, path)


def matrix_table(matrix: dict[str, Any]) -> str:
    """The conditions x claims table as HTML: each cell's verdict and key numbers."""


    e = html.escape
    head = "".join(f"<th>{e(TITLES.get(c, c))}</th>" for c in matrix["claims"])
    body = []
    for r in matrix["rows"]:
        cells = []
        for c in matrix["claims"]:
            cell = matrix["cells"][r["name"]].get(c)
            if cell is None:
                cells.append("<td>-</td>")
                continue
            keys = "<br>".join(e(key_text(k)) for k in cell["keys"])
            colour = "#d9f2d7" if cell["holds"] else "#f8d7d7"
            word = "holds" if cell["holds"] else "does not hold"
            cells.append(
                f"<td style='background:{colour}'><b>{word}</b><br><small>{keys}</small></td>"
            )
        body.append(f"<tr><th title='{e(r['label'])}'>{e(r['name'])}</th>{''.join(cells)}</tr>")
    return f"<table class='summary'><tr><th>world</th>{head}</tr>{''.join(body)}</table>"
