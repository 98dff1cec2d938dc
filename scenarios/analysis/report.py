"""The HTML report: for each figure the paper's claim, our figure and a computed verdict."""

from __future__ import annotations

import html
import json
import math
from pathlib import Path
from typing import Any

from robotsim.files import write_text_atomic
from scenarios.analysis.matrix import (
    KEY_MEANING,
    NOT_APPLICABLE,
    TITLES,
    cell_text,
    matrix_table,
    reading_title,
)
from scenarios.analysis.stats import fmt_ci
from scenarios.analysis.verdict import Outcome


def _verdict(o: Outcome) -> str:
    ok = o.holds
    cls = "holds" if ok else "fails"
    word = "holds" if ok else "does not hold"
    return f'<span class="{cls}">{word}</span>'


def _checks(o: Outcome) -> str:
    items = []
    for c in o.checks:
        mark = "&#10003;" if c.holds else "&#10007;"
        cls = "holds" if c.holds else "fails"
        items.append(
            f'<li><span class="{cls}">{mark}</span> {html.escape(c.claim)}<br><code>{html.escape(c.numbers)}</code></li>'
        )
    return "<ul>" + "".join(items) + "</ul>"


def _table1(o: Outcome) -> str:
    rows = "".join(
        f"<tr><td>{r['e']}</td><td>{r['paper']:+.4f}</td><td>{r['ours']:+.4f}</td>"
        f"<td>[{r['ci_low']:+.4f}, {r['ci_high']:+.4f}]</td><td>{r['runs']}</td></tr>"
        for r in o.table
    )
    return (
        "<table><tr><th>e</th><th>paper</th><th>this reproduction</th><th>95% CI</th><th>runs</th></tr>"
        + rows
        + "</table>"
    )


def _sweep(o: Outcome) -> str:
    if not o.table:
        return ""
    rows = "".join(
        f"<tr><td>{r['kappa_modb_pos']:g}</td><td>{r['steps_to_escape_after_reversal']:.1f}</td>"
        f"<td>[{r['ci_low']:.1f}, {r['ci_high']:.1f}]</td><td>{r['runs']}</td></tr>"
        for r in o.table
        if not math.isnan(r["ci_low"]) or True
    )
    return (
        "<table><tr><th>kappa_modb_pos</th><th>steps to escape after reversal</th><th>95% CI</th><th>runs</th></tr>"
        + rows
        + "</table>"
    )


STYLE = """
body { font-family: system-ui, sans-serif; max-width: 1100px; margin: 2em auto; color: #222; line-height: 1.4; }
h1 { font-size: 1.5em; } h2 { font-size: 1.15em; margin-top: 2em; border-bottom: 1px solid #ccc; }
.claim { background: #f4f6f8; padding: 0.6em 1em; border-left: 4px solid #6baed6; }
.holds { color: #1a7f37; font-weight: bold; } .fails { color: #c62828; font-weight: bold; } .na { color: #777777; }
img { max-width: 100%; border: 1px solid #ddd; } code { font-size: 0.85em; color: #444; }
table { border-collapse: collapse; margin: 0.5em 0; } td, th { border: 1px solid #ccc; padding: 0.2em 0.6em; text-align: right; }
.summary td:first-child { text-align: left; }
.facts th, .facts td { text-align: left; font-weight: normal; } .facts th { color: #555; }
.banner { background: #fff4d6; border: 1px solid #e0b000; padding: 0.6em 1em; }
"""


def write_report(
    out: Path, outcomes: list[Outcome], meta: dict[str, Any], video: str | None
) -> Path:
    """Write ``out/report.html`` (atomically) and return its path."""
    summary = "".join(
        f"<tr><td><a href='#{_attr(o.name)}'>{html.escape(o.title)}</a></td><td>{_verdict(o)}</td></tr>"
        for o in outcomes
    )
    parts = [
        "<!doctype html><html><head><meta charset='utf-8'><title>robotsim: paper reproduction</title>",
        f"<style>{STYLE}</style></head><body>",
        "<h1>Pain and self-preservation in autonomous robots: reproduction</h1>",
        _banner(meta),
        _facts(meta),
        f"<p>{html.escape(meta.get('description', ''))}</p>",
        f"<table class='summary'><tr><th>experiment</th><th>verdict</th></tr>{summary}</table>",
    ]
    for o in outcomes:
        parts.append(f"<h2 id='{_attr(o.name)}'>{html.escape(o.title)} &mdash; {_verdict(o)}</h2>")
        parts.append(f"<p class='claim'><b>The paper:</b> {html.escape(o.claim)}</p>")
        if o.figure:
            parts.append(f"<p><img src='{_attr(o.figure)}' alt='{_attr(o.title)}'></p>")
        if o.name == "table1":
            parts.append(_table1(o))
        elif o.table:
            parts.append(_sweep(o))
        parts.append("<p><b>Tests on the data:</b></p>" + _checks(o))
        for note in o.notes:
            parts.append(f"<p>{html.escape(note)}</p>")
        if o.mechanism:
            parts.append("<p><b>What the arbitrator saw</b> (measured on the same runs):</p>")
            parts.append(
                f"<p><img src='{_attr(o.mechanism)}' alt='mechanism of {_attr(o.title)}'></p>"
            )
        for note in o.mechanism_notes:
            parts.append(f"<p>{html.escape(note)}</p>")
        if o.csv:
            parts.append(f"<p>Data: <a href='{_attr(o.csv)}'>{html.escape(o.csv)}</a></p>")
    robots = out / "physics" / "physics.json"
    if robots.exists():  # `robotsim paper --world physics --out THIS/physics`

        matrix = json.loads(robots.read_text())
        parts.append(
            "<h2 id='robots'>The paper on the robots</h2>"
            f"<p>{html.escape(str(matrix['meta']['scale']))}; the same verdict code on the pymunk "
            "robots, beside the hex grid at the same scale. Details: "
            "<a href='physics/physics_report.html'>physics/physics_report.html</a>.</p>"
            + matrix_table(matrix)
            + "<p><img src='physics/physics.png' alt='claims x worlds'></p>"
        )
    studies = sorted(out.glob("*/study.json"))
    if studies:
        parts.append(
            "<h2 id='beyond'>Beyond the paper: robustness studies on the robots</h2>"
            "<p>Each study is a TOML file run by <code>robotsim robustness --config</code> into a "
            "folder beside this report; everything below is regenerated from its stored runs.</p>"
        )
        for path in studies:
            parts.append(_study_section(path))
    readings = out / "readings.json"
    if readings.exists():
        parts.append(_readings_section(readings))
    if video:
        parts.append("<h2 id='video'>A sample escape (physics world, three systems)</h2>")
        parts.append(f"<video src='{_attr(video)}' controls muted playsinline width='640'></video>")
    parts.append(
        "<h2>Run</h2><ul>"
        + "".join(
            f"<li>{html.escape(str(k))}: {html.escape(str(v))}</li>"
            for k, v in meta.items()
            if k != "description"
        )
        + "</ul>"
    )
    parts.append("</body></html>")
    path = out / "report.html"
    write_text_atomic(path, "\n".join(parts))
    return path


def _banner(meta: dict[str, Any]) -> str:
    """A quick run says so first: its verdicts are a smoke test, not the reproduction."""
    if not str(meta.get("mode", "")).startswith("quick"):
        return ""
    return (
        "<p class='banner'><b>Quick smoke run.</b> Fewer runs per arm and far fewer episodes "
        "than the paper (scale below): it checks that every experiment runs end to end. Its "
        "verdicts are <b>not</b> expected to match the paper's; <code>make paper</code> runs "
        "the paper-scale reproduction.</p>"
    )


def _facts(meta: dict[str, Any]) -> str:
    """Scale, date, version and wall time, above everything else."""
    rows = [
        (label, meta[key])
        for key, label in (
            ("scale", "scale"),
            ("date", "date"),
            ("version", "version"),
            ("wall time this invocation (s)", "wall time (s)"),
        )
        if key in meta
    ]
    if not rows:
        return ""
    body = "".join(
        f"<tr><th>{html.escape(k)}</th><td>{html.escape(str(v))}</td></tr>" for k, v in rows
    )
    return f"<table class='facts'>{body}</table>"


def _cell_class(cell: dict[str, Any] | None) -> str:
    """``holds``, ``fails`` or ``na`` (a claim that cannot act under this reading)."""
    if cell is not None and cell.get("applicable", True) is False:
        return "na"
    return "holds" if cell and cell.get("holds") else "fails"


def _readings_section(path: Path) -> str:
    """The claims x readings matrix of ``robotsim readings`` (the paper's reading first)."""

    m = json.loads(path.read_text())
    head = "".join(f"<th>{html.escape(TITLES.get(c, c))}</th>" for c in m["claims"])
    rows = []
    for r in m["readings"]:
        cells = m["cells"][r["name"]]
        tds = "".join(
            f"<td class='{_cell_class(cells.get(c))}'>"
            f"{html.escape(cell_text(cells.get(c)))}</td>"
            for c in m["claims"]
        )
        label = html.escape(reading_title(r))
        rows.append(f"<tr><td title='{_attr(r['label'])}'>{label}</td>{tds}</tr>")
    meaning = "".join(
        f"<li>{html.escape(TITLES.get(c, c))}: {html.escape(KEY_MEANING[c])}</li>"
        for c in m["claims"]
    )
    meta = "; ".join(f"{k}: {v}" for k, v in m.get("meta", {}).items())
    mech = []
    for r in m["readings"]:
        for fig, d in m.get("mechanism", {}).get(r["name"], {}).items():
            notes = " ".join(d.get("notes", []))
            mech.append(
                f"<li><a href='{_attr(d['figure'])}'>{html.escape(reading_title(r))}, "
                f"{html.escape(fig)}</a>: {html.escape(notes)}</li>"
            )
    return (
        "<h2 id='readings'>Which claims hold under which reading of the paper</h2>"
        "<p>Each row reruns every experiment with one ambiguity of the paper read another way "
        "(docs/paper-vs-implementation.md); the same verdict code as above. "
        f"{html.escape(meta)}</p>"
        "<p><img src='readings.png' alt='claims x readings'></p>"
        f"<table class='summary'><tr><th>reading</th>{head}</tr>{''.join(rows)}</table>"
        f"<p>Key numbers (mean and 95% interval over seeds):</p><ul>{meaning}</ul>"
        + (f"<p class='na'>{html.escape(NOT_APPLICABLE)}</p>" if "class='na'" in "".join(rows) else "")
        + (
            f"<p>What the arbitrator saw under each reading:</p><ul>{''.join(mech)}</ul>"
            if mech
            else ""
        )
    )


def _attr(text: object) -> str:
    """Text for an HTML attribute in single quotes (quotes escaped too)."""
    return html.escape(str(text), quote=True)


def _study_section(path: Path) -> str:
    """One robustness study (its ``study.json``): question, what the data say, figures,
    the comparisons' verdicts, the transfer table."""

    data = json.loads(path.read_text())
    folder = path.parent.name
    mark = {True: "<span class='holds'>&#10003;</span>", False: "<span class='fails'>&#10007;</span>"}
    parts = [
        f"<h3>{html.escape(data['name'])} <small>({data['runs']} runs, {len(data['conditions'])} "
        f"conditions; <code>{html.escape(folder)}/</code>)</small></h3>",
        f"<p><i>{html.escape(data['question'])}</i></p>" if data.get("question") else "",
        "<p><b>What the data say:</b> " + html.escape(" ".join(data.get("summary", []))) + "</p>",
    ]
    for name, v in data["outcomes"].items():
        for fig in v.get("figures", []):
            parts.append(f"<p><img src='{_attr(folder)}/{_attr(fig)}' alt='{_attr(name)}'></p>")
        if name == "transfer" and v.get("table"):
            rows = "".join(
                f"<tr><td>{html.escape(r['net'])}</td><td>{r['hex_world']:.3f}</td><td>{r['physics_world']:.3f}</td></tr>"
                for r in v["table"]
            )
            parts.append(
                "<p><b>Transfer of the Pavlovian net</b> (mean fear per step)</p>"
                "<table><tr><th>prey</th><th>hex world</th><th>physics world</th></tr>" + rows + "</table>"
            )
        if v.get("comparisons"):  # at a glance: the baseline difference, where it holds

            rows = "".join(
                f"<tr><td>{mark[c['holds']]}</td><td>{html.escape(c['claim'])}</td><td>"
                + (html.escape(fmt_ci(*k["baseline"])) if k["baseline"] else "too few seeds")
                + f"</td><td>{k['better_at']} of {k['judged']}</td></tr>"
                for c, k in zip(v["checks"], v["comparisons"], strict=True)
            )
            parts.append(
                "<table><tr><th></th><th>comparison</th><th>difference at the baseline (95% "
                "interval)</th><th>better at (conditions)</th></tr>" + rows + "</table>"
            )
        if v["checks"]:
            rows = "".join(
                f"<tr><td>{mark[c['holds']]}</td><td>{html.escape(c['claim'])}</td>"
                f"<td><code>{html.escape(c['numbers'])}</code></td></tr>"
                for c in v["checks"]
            )
            parts.append("<table><tr><th></th><th>claim</th><th>numbers (95% intervals)</th></tr>" + rows + "</table>")
    parts.append(
        f"<p>Data: <a href='{_attr(folder)}/study_runs.csv'>study_runs.csv</a> (one row per run), "
        f"<a href='{_attr(folder)}/study_episodes.csv.gz'>study_episodes.csv.gz</a> (one row per episode), "
        f"<a href='{_attr(folder)}/study.md'>study.md</a>.</p>"
    )
    return "\n".join(p for p in parts if p)
