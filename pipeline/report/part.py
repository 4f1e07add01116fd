"""`<part>/report.html`: one self-contained page per part, from its summary.json and report.npz."""
from __future__ import annotations

import numpy as np

from ..simulate.coverage import UNIFORMITY_BAND
from . import figures as figs
from .data import ReportData, reachability_text
from .html import esc, figure_block, page

MAX_PROBLEMS_SHOWN = 200  # a part can have thousands (one per split stroke); the summary keeps them all


def _figure(label: str, value: str, note: str = "", cls: str = "") -> str:
    """One key figure. label and value are ours; note may hold escaped user text."""
    return (f'<div class="figure"><div class="label">{esc(label)}</div>'
            f'<div class="value {cls}">{esc(value)}</div>'
            + (f'<div class="note">{note}</div>' if note else "") + "</div>")


def _pct(x) -> str:
    return "–" if x is None else f"{100 * x:.1f} %"


def planner_text(summary: dict) -> tuple[str, str]:
    """The planner as (what, detail): the model's checkpoint and its sha256, or where the paths came from."""
    model = summary.get("model")
    if isinstance(model, dict):  # a checkpoint: its name and version where it has them, and its sha256
        name = model.get("name") or model.get("checkpoint", "?")
        version = f" {model['version']}" if model.get("version") else ""
        return f"model {name}{version}", f"{model.get('checkpoint', '')} sha256 {model.get('sha256') or '?'}"
    text = str(model or summary.get("plan", {}).get("planner", "?"))
    if text.startswith("paths from "):
        return "paths given", text
    if text == "raster":
        pitch = summary.get("plan", {}).get("pitch_mm")
        return "raster (geometric)", f"pass pitch {pitch:g} mm" if isinstance(pitch, (int, float)) else ""
    return text, ""


def key_figures(summary: dict) -> str:
    """The grid of key figures at the top of the page."""
    cf = summary.get("coverage_figures") or {}
    cov = summary.get("coverage")
    if cov is None:
        coverage = _figure("coverage", "not simulated")
    else:
        rel = cf.get("relative_coverage")
        note = (f"target {cf['target_um']:.1f} µm; {cf.get('n_uncovered_faces', 0)} faces "
                f"({cf.get('uncovered_area_mm2', 0) / 100:.0f} cm²) below it")
        if rel is not None:
            note += f"; relative to the reference {_pct(rel)}"
        coverage = _figure("coverage (absolute)", _pct(cov), esc(note), "good" if cov >= 0.95 else "warn")
    items = [coverage]
    film = cf.get("film")
    if film:
        lo, hi = film["band_um"]
        items.append(_figure("film in spec", _pct(film["in_spec"]),
                             esc(f"share of the {film['share_of']} with {lo:.1f}-{hi:.1f} µm (target "
                                 f"{film['target_um']:.1f} µm ±{100 * film['tolerance']:.0f} %); thin "
                                 f"{_pct(film['thin'])}, heavy {_pct(film['heavy'])}, over twice the target "
                                 f"{_pct(film['over_double_target'])}, max {film['max_um']:.0f} µm"),
                             "good" if film["in_spec"] >= 0.7 else "warn"))
    whole = cf.get("visible_surface")
    if whole:
        note = f"of the {whole['share_of']}, {whole['area_mm2'] / 1e4:.0f} cm²; in spec {_pct(whole['film_in_spec'])}"
        if whole["cannot_paint_share"] > 0:
            note += f"; the cell cannot paint {_pct(whole['cannot_paint_share'])} of it: {whole['cannot_paint_why']}"
        items.append(_figure("coverage of the whole visible surface", _pct(whole["coverage"]), esc(note)))
    if cf:
        uni = cf.get("uniformity")
        items.append(_figure("film uniformity", _pct(uni),
                             esc(f"share of the paintable area within ±{100 * UNIFORMITY_BAND:.0f} % of the mean "
                                 f"{cf['thickness_mean_um']:.1f} µm (p5 {cf['thickness_p5_um']:.1f}, "
                                 f"p95 {cf['thickness_p95_um']:.1f} µm)")))
    items += [
        _figure("paths", f"{summary.get('n_paths', 0)}",
                esc(f"painted, of {summary.get('n_paths_planned', summary.get('n_paths', 0))} planned; "
                    f"{summary.get('n_poses', 0)} poses ({summary.get('n_poses_before_rdp', 0)} before RDP)")),
        _figure("painted length", f"{summary.get('path_length_mm', 0) / 1000:.2f} m"),
        _figure("spray time", f"{summary.get('spray_time_s', 0):.1f} s"),
        _figure("cycle time", f"{summary.get('cycle_time_s', 0):.1f} s"),
        _figure("reachability", esc(reachability_text(summary)),
                esc(f"presentations used: {', '.join(map(str, summary.get('presentations_used', [])))}"),
                "good" if summary.get("reachable") else "bad"),
        _figure("planner", planner_text(summary)[0], esc(planner_text(summary)[1])),
        _figure("cell", str(summary.get("cell", "?")), esc(f"robot {summary.get('robot', '?')}")),
        _figure("config hash", str(summary.get("config_sha256", ""))[:16],
                esc(f"ocmg {summary.get('ocmg_version', '?')}")),
        _figure("units", str(summary.get("units", "?")), esc(summary.get("units_reason", ""))),
        _figure("problems", str(len(summary.get("problems", []))), cls="warn" if summary.get("problems") else "good"),
    ]
    return '<div class="figures">' + "".join(items) + "</div>"


def _paths_table(data: ReportData) -> str:
    """Per path: its presentation, poses, length and unreachable poses."""
    if not len(data.path_poses):
        return "<p>No paths.</p>"
    bad = np.bincount(data.unreachable_path, minlength=len(data.path_poses)) if len(data.unreachable_path) else \
        np.zeros(len(data.path_poses), int)
    rows = "".join(
        f"<tr><td class='num'>{p}</td>"
        f"<td>{esc(figs.presentation_label(data, int(k)) if k >= 0 else 'not painted')}</td>"
        f"<td class='num'>{n}</td><td class='num'>{length / 1000:.2f}</td>"
        f"<td class='num{' bad' if b else ''}'>{b}</td></tr>"
        for p, (k, n, length, b) in enumerate(zip(data.path_presentation, data.path_poses, data.path_length_mm, bad)))
    return ("<table><thead><tr><th class='num'>path</th><th>presentation</th><th class='num'>poses</th>"
            "<th class='num'>length m</th><th class='num'>unreachable</th></tr></thead>"
            f"<tbody>{rows}</tbody></table>")


def _cavities_table(summary: dict) -> str:
    """Per cavity (compartment, open top): where, its opening, how much of its inside is painted and why not all."""
    cavities = summary.get("cavities") or []
    if not cavities:
        return ""
    rows = "".join(
        f"<tr><td class='num'>{c['cavity']}</td><td>{esc(', '.join(f'{x:.0f}' for x in c['centre_mm']))}</td>"
        f"<td>{esc(' x '.join(f'{x:.0f}' for x in c['size_mm']))}</td><td>{esc(c['opens_toward'])}</td>"
        f"<td class='num{' bad' if c['painted'] < 0.95 else ''}'>{_pct(c['painted'])}</td>"
        f"<td>{'<br>'.join(esc(w) for w in c['why']) or '-'}</td></tr>" for c in cavities)
    return ("<h2>Cavities</h2><table><thead><tr><th class='num'>cavity</th><th>centre mm</th><th>size mm</th>"
            "<th>opens toward</th><th class='num'>inside painted</th><th>why not all</th></tr></thead>"
            f"<tbody>{rows}</tbody></table>")


def part_report(summary: dict, data: ReportData) -> str:
    """The whole page of one part, as text."""
    name = esc(summary.get("part", "?"))
    cf = summary.get("coverage_figures") or {}
    problems = summary.get("problems", [])
    more = (f"<li>… and {len(problems) - MAX_PROBLEMS_SHOWN} more, all in summary.json</li>"
            if len(problems) > MAX_PROBLEMS_SHOWN else "")
    problem_list = ("<ul class='problems'>" + "".join(f"<li>{esc(p)}</li>" for p in problems[:MAX_PROBLEMS_SHOWN])
                    + more + "</ul>" if problems else "<p class='good'>None.</p>")
    plots = []
    if data.simulated and len(data.histogram_area_mm2):
        plots.append(("Film thickness", figure_block(figs.thickness_histogram(data, cf), "plot-thickness")))
    coverage_plot = figs.presentation_coverage_plot(data, cf)
    if coverage_plot is not None:
        plots.append(("Coverage per presentation", figure_block(coverage_plot, "plot-presentations")))
    plots.append(("TCP speed", figure_block(figs.speed_plot(data), "plot-speed")))
    plot_html = "".join(f"<section><h2>{esc(t)}</h2>{b}</section>" for t, b in plots)
    ingest_log = "".join(f"<li>{esc(line)}</li>" for line in summary.get("ingest_log", []))
    timings = ", ".join(f"{esc(k)} {v:.1f} s" for k, v in (summary.get("seconds") or {}).items())
    body = f"""
<h1>{name}</h1>
<p class="sub">{esc(summary.get("source", ""))}</p>
{key_figures(summary)}
<h2>Part, film and paths</h2>
<p class="hint">Drag to turn, scroll to zoom. Click a legend entry to show or hide a layer; click a presentation's
title to toggle all its paths. Cones point along each path; dashed lines are spray-off moves.</p>
{figure_block(figs.view_3d(data, cf.get("target_um")), "view-3d")}
<div class="plots">{plot_html}</div>
<section><h2>Joint angles</h2>{figure_block(figs.joints_plot(data), "plot-joints")}</section>
{_cavities_table(summary)}
<h2>Problems</h2>
{problem_list}
<h2>Paths</h2>
{_paths_table(data)}
<h2>Ingest</h2>
<ul>{ingest_log}</ul>
<p class="hint">Stage times: {timings}</p>
"""
    return page(f"{name} · ocmg report", body, with_plotly=True)
