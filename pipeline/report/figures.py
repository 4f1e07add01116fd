"""The plotly figures of a part's report: the 3D view and the plots. No text from an input file goes in here
(plotly renders some HTML tags in its texts); names are the page's, escaped there."""
from __future__ import annotations

import numpy as np
import plotly.graph_objects as go
from plotly.colors import qualitative
from plotly.subplots import make_subplots

from .data import ReportData

PATH_COLOURS = qualitative.Dark24
TEMPLATE = "none"  # plotly.js defaults (white, light grid); a named template costs 0.3 s a figure
MAX_PLOT_SAMPLES = 3000


def presentation_label(data: ReportData, k: int) -> str:
    """'presentation 1 (turntable at 90.0 deg)' or 'presentation 1'."""
    labels = data.presentation_labels
    return f"presentation {k} ({labels[k]})" if k < len(labels) else f"presentation {k}"


def view_3d(data: ReportData, target_um: float | None) -> go.Figure:
    """The part coloured by film thickness, the paths (one colour each, cones for their direction), spray-off moves
    dashed, unreachable poses and uncovered faces; one legend entry (a toggle) per layer, paths grouped by
    presentation."""
    fig = go.Figure()
    v, f = data.mesh_vertices_mm, data.mesh_faces
    part_points = v if len(v) else (data.points_mm if len(data.points_mm) else data.positions_mm[data.spray])
    diag = float(np.linalg.norm(np.ptp(part_points, axis=0))) if len(part_points) else 1.0  # the part's size
    if len(f):
        paint = data.exterior if data.simulated else np.ones(len(f), bool)
        if data.simulated:
            top = float(np.nanpercentile(data.thickness_um[paint], 99)) if paint.any() else 1.0
            fig.add_trace(_mesh(v, f[paint], name="film thickness", intensity=data.thickness_um[paint],
                                intensitymode="cell", colorscale="Viridis", cmin=0.0, cmax=max(top, 1e-6),
                                colorbar=dict(title=dict(text="film µm"), x=1.0, len=0.75), showscale=True))
        else:
            fig.add_trace(_mesh(v, f[paint], name="part (not simulated)", color="#b0b0b0"))
        if data.simulated and (~paint).any():
            fig.add_trace(_mesh(v, f[~paint], name="not paintable (hidden)", color="#d9d9d9", opacity=0.6))
        if data.uncovered.any():
            fig.add_trace(_mesh(*_lifted(v, f[data.uncovered], 0.002 * diag), name=_uncovered_name(target_um),
                                color="#ff00aa"))
    if len(data.points_mm):
        p = data.points_mm
        fig.add_trace(go.Scatter3d(x=p[:, 0], y=p[:, 1], z=p[:, 2], mode="markers", name="part (points)",
                                   marker=dict(size=1.5, color="#909090"), hoverinfo="skip"))
    _add_paths(fig, data, diag)
    _add_moves(fig, data)
    if len(data.unreachable_path):
        u = data.unreachable_positions_mm
        text = [f"path {p}, pose {i}: {r}" for p, i, r in
                zip(data.unreachable_path, data.unreachable_index, data.unreachable_reason)]
        fig.add_trace(go.Scatter3d(x=u[:, 0], y=u[:, 1], z=u[:, 2], mode="markers", text=text, hoverinfo="text",
                                   name=f"unreachable poses ({len(u)})",
                                   marker=dict(size=5, color="red", symbol="x")))
    fig.update_layout(template=TEMPLATE, height=720, margin=dict(l=0, r=0, t=10, b=0), scene=_part_box(part_points),
                      legend=dict(groupclick="toggleitem", itemsizing="constant", x=0.0, y=1.0,
                                  bgcolor="rgba(255,255,255,0.7)"),
                      uirevision="keep")
    return fig


def _part_box(points: np.ndarray, margin: float = 0.12) -> dict:
    """Scene axes framing the part (grown by margin x its diagonal), true to scale: air moves that swing far out
    would otherwise shrink the part to a speck; they are clipped until the user zooms out."""
    titles = dict(xaxis_title="x mm", yaxis_title="y mm", zaxis_title="z mm")
    if not len(points):
        return dict(aspectmode="data", **titles)
    lo, hi = points.min(axis=0).astype(float), points.max(axis=0).astype(float)
    grow = margin * float(np.linalg.norm(hi - lo)) + 1.0
    lo, hi = lo - grow, hi + grow
    ratio = (hi - lo) / (hi - lo).max()
    return dict(aspectmode="manual", aspectratio=dict(x=ratio[0], y=ratio[1], z=ratio[2]),
                xaxis=dict(range=[lo[0], hi[0]], title="x mm"), yaxis=dict(range=[lo[1], hi[1]], title="y mm"),
                zaxis=dict(range=[lo[2], hi[2]], title="z mm"))


def _uncovered_name(target_um):
    return "uncovered faces" + (f" (< {target_um:.1f} µm)" if target_um is not None else "")


def _mesh(vertices, faces, **kw) -> go.Mesh3d:
    """A Mesh3d of the given faces with only the vertices they use, in compact dtypes (float32, uint16 indices
    where they fit): the page's size is mostly its meshes."""
    vertices, faces = _compact(vertices, faces)
    return go.Mesh3d(x=vertices[:, 0], y=vertices[:, 1], z=vertices[:, 2], i=faces[:, 0], j=faces[:, 1],
                     k=faces[:, 2], flatshading=True, showlegend=True, hoverinfo="skip" if "intensity" not in kw
                     else "all", lighting=dict(ambient=0.55, diffuse=0.6, specular=0.05), **kw)


def _compact(vertices, faces):
    used, inverse = np.unique(faces, return_inverse=True)
    index = np.uint16 if len(used) < 65536 else np.int32
    return np.asarray(vertices[used], np.float32), inverse.reshape(-1, 3).astype(index)


def _lifted(vertices, faces, offset_mm):
    """The faces moved offset_mm along their vertex normals (so they show above the part's surface)."""
    vertices, faces = _compact(vertices, faces)
    v = vertices.astype(float)
    tri = v[faces]
    n = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])  # area-weighted face normals
    normals = np.zeros_like(v)
    for c in range(3):
        np.add.at(normals, faces[:, c], n)
    normals /= np.maximum(np.linalg.norm(normals, axis=1, keepdims=True), 1e-12)
    return v + offset_mm * normals, faces


def _add_paths(fig: go.Figure, data: ReportData, diag: float) -> None:
    """One trace per painting path (its painting samples), grouped by presentation, and cones showing its
    direction."""
    painting = data.spray & (data.path_id >= 0)
    paths = np.unique(data.path_id[painting])
    first = [int(data.presentation[np.flatnonzero(painting & (data.path_id == p))[0]]) for p in paths]
    for _, path in sorted(zip(first, paths)):  # the legend lists the presentations in order
        sel = np.flatnonzero(painting & (data.path_id == path))
        p = data.positions_mm[sel]
        gaps = np.flatnonzero(np.diff(sel) > 1)  # a split stroke: do not join its pieces
        p = np.insert(p, gaps + 1, np.nan, axis=0).astype(np.float32)
        k = int(data.presentation[sel[0]])
        colour = PATH_COLOURS[int(path) % len(PATH_COLOURS)]
        group = presentation_label(data, k)
        fig.add_trace(go.Scatter3d(x=p[:, 0], y=p[:, 1], z=p[:, 2], mode="lines", name=f"path {path}",
                                   legendgroup=f"presentation {k}", legendgrouptitle=dict(text=group),
                                   line=dict(color=colour, width=5),
                                   hovertemplate=f"path {path} · {group}<extra></extra>"))
        q = data.positions_mm[sel].astype(float)
        seg = np.linalg.norm(np.diff(q, axis=0), axis=1)
        if not len(seg) or seg.sum() == 0:
            continue
        s = np.r_[0.0, np.cumsum(seg)]
        n_cones = int(np.clip(s[-1] // (0.15 * diag), 1, 8))
        at = (np.arange(n_cones) + 0.5) / n_cones * s[-1]
        idx = np.clip(np.searchsorted(s, at), 1, len(q) - 1)
        d = q[idx] - q[idx - 1]
        d /= np.maximum(np.linalg.norm(d, axis=1, keepdims=True), 1e-12)
        c = q[idx - 1] + (at - s[idx - 1])[:, None] * d
        size = 0.03 * diag
        fig.add_trace(go.Cone(x=c[:, 0], y=c[:, 1], z=c[:, 2], u=d[:, 0] * size, v=d[:, 1] * size,
                              w=d[:, 2] * size, sizemode="raw", anchor="center", showscale=False,
                              colorscale=[[0, colour], [1, colour]], legendgroup=f"presentation {k}",
                              showlegend=False, hoverinfo="skip", name=f"path {path} direction"))


def _add_moves(fig: go.Figure, data: ReportData) -> None:
    """Spray-off moves (approach, retract, air moves) as one dashed trace, broken at re-presentations."""
    off = ~data.spray
    if not off.any():
        return
    # the off samples and their neighbours (so the dashes meet the paths), in runs cut at presentation changes
    keep = off | np.r_[off[1:], False] | np.r_[False, off[:-1]]
    cut = np.r_[True, ~keep[:-1] | (np.diff(data.presentation) != 0)]
    run_id = np.cumsum(cut)[keep]
    index = np.flatnonzero(keep)
    step = max(1, -(-len(index) // MAX_PLOT_SAMPLES))  # air moves are smooth: every step-th sample and each end
    pieces = []
    for r in np.unique(run_id):
        i = index[run_id == r]
        pieces += [data.positions_mm[np.unique(np.r_[i[::step], i[-1]])], np.full((1, 3), np.nan)]
    p = np.concatenate(pieces).astype(np.float32)
    fig.add_trace(go.Scatter3d(x=p[:, 0], y=p[:, 1], z=p[:, 2], mode="lines", name="spray-off moves",
                               connectgaps=False, line=dict(color="#555555", width=2, dash="dash"),
                               hoverinfo="skip"))


def thickness_histogram(data: ReportData, figures: dict) -> go.Figure:
    """Area share of the paintable exterior per film thickness, with the paint specification's band, the mean and
    the coverage threshold."""
    edges, area = data.histogram_edges_um.astype(float), data.histogram_area_mm2.astype(float)
    share = 100 * area / max(area.sum(), 1e-12)
    fig = go.Figure(go.Bar(x=(edges[:-1] + edges[1:]) / 2, y=share, width=np.diff(edges), name="film",
                           marker_color="#3b6fb6", hovertemplate="%{x:.1f} µm: %{y:.2f} % of the area<extra></extra>"))
    mean, target, film = figures.get("thickness_mean_um"), figures.get("target_um"), figures.get("film")
    if film:
        lo, hi = film["band_um"]
        fig.add_vrect(x0=lo, x1=hi, fillcolor="#4caf50", opacity=0.18, line_width=0,
                      annotation_text=f"in spec: {film['target_um']:.1f} µm ±{100 * film['tolerance']:.0f} %",
                      annotation_position="top right")
    if mean:
        fig.add_vline(x=mean, line_color="#3b6fb6", line_dash="dot", annotation_text=f"mean {mean:.1f} µm",
                      annotation_position="top left")
    if target is not None:
        fig.add_vline(x=target, line_color="#d62728", line_width=2, annotation_text=f"covered from {target:.1f} µm",
                      annotation_position="bottom right")
    fig.update_layout(template=TEMPLATE, height=340, margin=dict(l=60, r=20, t=30, b=50), bargap=0,
                      xaxis_title="film thickness µm", yaxis_title="% of the paintable area", showlegend=False)
    return fig


def _thinned(data: ReportData) -> np.ndarray:
    """Indices of at most MAX_PLOT_SAMPLES trajectory samples for the time plots (every k-th sample, plus the
    fastest sample of each run of k, so that no speed peak disappears)."""
    n = len(data.time_s)
    step = max(1, -(-n // MAX_PLOT_SAMPLES))
    if step == 1:
        return np.arange(n)
    pad = -n % step
    v = np.r_[data.speed_mm_s, np.full(pad, -np.inf)].reshape(-1, step)
    peaks = np.arange(0, n + pad, step) + v.argmax(axis=1)
    return np.unique(np.r_[np.arange(0, n, step), peaks[peaks < n], n - 1])


def speed_plot(data: ReportData) -> go.Figure:
    """TCP speed over time, painting samples apart from the other moves, with the paint speed cap."""
    keep = _thinned(data)
    t, v, on = data.time_s[keep].astype(np.float32), data.speed_mm_s[keep], data.spray[keep]
    fig = go.Figure()
    fig.add_trace(go.Scatter(x=t, y=np.where(~on, v, np.nan).astype(np.float32), mode="lines", name="spray off",
                             line=dict(color="#999999", width=1)))
    fig.add_trace(go.Scatter(x=t, y=np.where(on, v, np.nan).astype(np.float32), mode="lines", name="painting",
                             line=dict(color="#1f77b4", width=1.5)))
    cap = float(data.paint_speed_mm_s)
    fig.add_hline(y=cap, line_color="#d62728", line_dash="dash", annotation_text=f"paint speed cap {cap:g} mm/s",
                  annotation_position="top left")
    fig.update_layout(template=TEMPLATE, height=320, margin=dict(l=60, r=20, t=30, b=50), xaxis_title="time s",
                      yaxis_title="TCP speed mm/s", legend=dict(orientation="h", y=1.12))
    return fig


def joints_plot(data: ReportData) -> go.Figure:
    """Each joint's angle over time against its limits."""
    fig = make_subplots(rows=3, cols=2, shared_xaxes=True, vertical_spacing=0.08, horizontal_spacing=0.08,
                        subplot_titles=[f"J{j + 1}" for j in range(6)])
    keep = _thinned(data)
    t = data.time_s[keep].astype(np.float32)
    for j in range(6):
        row, col = j // 2 + 1, j % 2 + 1
        lo, hi = (float(x) for x in data.joint_limits_deg[j])
        fig.add_trace(go.Scatter(x=t, y=data.joints_deg[keep, j], mode="lines", line=dict(color="#1f77b4", width=1),
                                 name=f"J{j + 1}", showlegend=False), row=row, col=col)
        ends = [float(t[0]), float(t[-1])] if len(t) else [0.0, 1.0]
        fig.add_trace(go.Scatter(x=ends + [None] + ends, y=[lo, lo, None, hi, hi], mode="lines", hoverinfo="skip",
                                 line=dict(color="#d62728", dash="dash", width=1), showlegend=False,
                                 name=f"J{j + 1} limits"), row=row, col=col)  # a trace: add_hline is slow here
        span = hi - lo
        fig.update_yaxes(range=[lo - 0.05 * span, hi + 0.05 * span], title_text="deg", row=row, col=col)
    fig.update_xaxes(title_text="time s", row=3)
    fig.update_layout(template=TEMPLATE, height=620, margin=dict(l=60, r=20, t=40, b=50))
    return fig


def presentation_coverage_plot(data: ReportData, figures: dict) -> go.Figure | None:
    """Coverage of the paint laid in each presentation alone and cumulatively; None without that breakdown."""
    rows = figures.get("coverage_by_group") or []
    if not rows:
        return None
    labels = [presentation_label(data, r["group"]) for r in rows]
    fig = go.Figure([go.Bar(x=labels, y=[100 * r["coverage"] for r in rows], name="this presentation alone",
                            marker_color="#8fb3de"),
                     go.Bar(x=labels, y=[100 * r["cumulative_coverage"] for r in rows],
                            name="with the presentations before", marker_color="#2a5ea8")])
    fig.update_layout(template=TEMPLATE, height=320, margin=dict(l=60, r=20, t=30, b=50), barmode="group",
                      yaxis=dict(title="coverage %", range=[0, 100]), legend=dict(orientation="h", y=1.12))
    return fig
