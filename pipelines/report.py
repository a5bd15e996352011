"""One self-contained HTML report of a learned skill: the thesis's figures on a run's artifacts.

Everything is inline (CSS and SVG drawn here, no plotting library, no script, no external
resource), the output is deterministic (same artifacts and arguments: same bytes) and written
atomically. Figures (each a <figure id=...> with a caption naming the thesis figure):

  fig-4-3      MSV with thresholds c and c*k and the candidate markers, per demo
  fig-4-1      one joint: straight average vs uniform-length average vs aligned average
               (thesis Figs 4-1, 4-2, 5-7)
  fig-5-6      candidate vs chosen markers, a timeline per demo
  fig-6-4      absolute vs object-frame end-effector paths (x-y and x-z projections)
  fig-6-5      sigma_abs, sigma_obj and Upsilon on canonical time
  fig-6-6      joint-RBF, objective and blended paths for a new object point (Figs 6-6, 6-7)
  fig-6-3      error map of the joint RBF alone over a grid in the plane of the object points

Usage: python -m pipelines.report ARTIFACTS [--out report.html] [--name NAME]
"""

from __future__ import annotations

import argparse
import html
import itertools
import json
import math
from pathlib import Path

import numpy as np
import pandas as pd

from pipelines.io import read_metadata, write_text_atomic

FIGURE_IDS = ("fig-4-3", "fig-4-1", "fig-5-6", "fig-6-4", "fig-6-5", "fig-6-6", "fig-6-3")
MAX_POINTS = 400
PALETTE = ("#1f77b4", "#ff7f0e", "#2ca02c", "#d62728", "#9467bd", "#8c564b", "#e377c2", "#7f7f7f", "#bcbd22", "#17becf")

CSS = """
body{font-family:system-ui,-apple-system,"Segoe UI",Roboto,sans-serif;margin:24px;color:#222;max-width:1180px}
h1{font-size:22px}h2{font-size:17px;margin-top:28px}
figure{margin:18px 0;padding:10px;border:1px solid #ddd;border-radius:6px;background:#fff}
figcaption{font-size:13px;color:#444;margin-top:6px}
.panels{display:flex;flex-wrap:wrap;gap:8px}
svg{background:#fff}
svg text{font-family:system-ui,sans-serif;fill:#333}
table{border-collapse:collapse;font-size:13px;margin:8px 0}
td,th{border:1px solid #ccc;padding:3px 8px;text-align:left}
th{background:#f3f3f3}
td.num{text-align:right;font-family:ui-monospace,monospace}
.legend{font-size:12px;margin:4px 0}.legend span{margin-right:14px;white-space:nowrap}
.sw{display:inline-block;width:18px;height:3px;vertical-align:middle;margin-right:4px}
.none{color:#888;font-style:italic}
"""


# --------------------------------------------------------------------------- SVG helpers


def _f(v: float) -> str:
    """A coordinate, fixed precision (deterministic, short)."""
    s = f"{v:.2f}"
    return "0.00" if s == "-0.00" else s


def _esc(s) -> str:
    return html.escape(str(s), quote=True)


def downsample(*arrays: np.ndarray, n: int = MAX_POINTS) -> list[np.ndarray]:
    """Every array at about n evenly spaced indices (the last kept)."""
    m = len(arrays[0])
    if m <= n:
        return [np.asarray(a) for a in arrays]
    idx = np.unique(np.linspace(0, m - 1, n).round().astype(int))
    return [np.asarray(a)[idx] for a in arrays]


def nice_ticks(lo: float, hi: float, n: int = 5) -> list[float]:
    if not (math.isfinite(lo) and math.isfinite(hi)) or hi <= lo:
        return [lo]
    raw = (hi - lo) / max(n - 1, 1)
    mag = 10 ** math.floor(math.log10(raw))
    step = min((s * mag for s in (1, 2, 2.5, 5, 10) if s * mag >= raw), default=10 * mag)
    start = math.ceil(lo / step - 1e-9) * step
    ticks = []
    v = start
    while v <= hi + 1e-9 * step:
        ticks.append(0.0 if abs(v) < step * 1e-9 else v)
        v += step
    return ticks


def _tick_label(v: float) -> str:
    if v == 0:
        return "0"
    a = abs(v)
    if a >= 1e4 or a < 1e-3:
        return f"{v:.1e}"
    return f"{v:.4g}"


_CLIP_IDS = itertools.count()  # unique in the process; _stable_ids renumbers them per report


class Panel:
    """A small x-y plot: lines, points, horizontal and vertical rules, drawn to an SVG string."""

    def __init__(self, title: str = "", xlabel: str = "", ylabel: str = "", width: int = 370, height: int = 240, equal: bool = False):
        self.title, self.xlabel, self.ylabel = title, xlabel, ylabel
        self.width, self.height, self.equal = width, height, equal
        self.lines: list[tuple] = []
        self.points: list[tuple] = []
        self.hlines: list[tuple] = []
        self.vlines: list[tuple] = []
        self.ylim: tuple[float, float] | None = None

    def line(self, x, y, color="#1f77b4", width=1.5, dash=None, opacity=1.0):
        x, y = np.asarray(x, float), np.asarray(y, float)
        ok = np.isfinite(x) & np.isfinite(y)
        x, y = downsample(x[ok], y[ok])
        if len(x):
            self.lines.append((x, y, color, width, dash, opacity))
        return self

    def point(self, x, y, color="#000", shape="cross", size=5.0):
        if math.isfinite(x) and math.isfinite(y):
            self.points.append((float(x), float(y), color, shape, size))
        return self

    def hline(self, y, color="#888", dash="4 3", label=""):
        if math.isfinite(y):
            self.hlines.append((float(y), color, dash, label))
        return self

    def vline(self, x, color="#888", dash=None, width=1.0):
        if math.isfinite(x):
            self.vlines.append((float(x), color, dash, width))
        return self

    def _bounds(self):
        xs = [a for l in self.lines for a in (l[0].min(), l[0].max())] + [p[0] for p in self.points] + [v[0] for v in self.vlines]
        ys = [a for l in self.lines for a in (l[1].min(), l[1].max())] + [p[1] for p in self.points] + [h[0] for h in self.hlines]
        x0, x1 = (min(xs), max(xs)) if xs else (0.0, 1.0)
        y0, y1 = self.ylim if self.ylim else ((min(ys), max(ys)) if ys else (0.0, 1.0))
        if x1 - x0 < 1e-12:
            x0, x1 = x0 - 0.5 * max(abs(x0), 1e-3), x1 + 0.5 * max(abs(x1), 1e-3)
        if y1 - y0 < 1e-12:
            y0, y1 = y0 - 0.5 * max(abs(y0), 1e-3), y1 + 0.5 * max(abs(y1), 1e-3)
        py = 0.05 * (y1 - y0)
        return x0, x1, y0 - py, y1 + py

    def svg(self) -> str:
        W, H = self.width, self.height
        L, R, T, B = 58, 10, 22 if self.title else 10, 36
        pw, ph = W - L - R, H - T - B
        x0, x1, y0, y1 = self._bounds()
        if self.equal:  # same metres per pixel on both axes
            sx, sy = (x1 - x0) / pw, (y1 - y0) / ph
            s = max(sx, sy)
            cx, cy = 0.5 * (x0 + x1), 0.5 * (y0 + y1)
            x0, x1 = cx - 0.5 * s * pw, cx + 0.5 * s * pw
            y0, y1 = cy - 0.5 * s * ph, cy + 0.5 * s * ph

        def X(v):
            return L + (np.asarray(v, float) - x0) / (x1 - x0) * pw

        def Y(v):
            return T + ph - (np.asarray(v, float) - y0) / (y1 - y0) * ph

        out = [f'<svg width="{W}" height="{H}" viewBox="0 0 {W} {H}" role="img">']
        out.append(f'<rect x="{L}" y="{T}" width="{pw}" height="{ph}" fill="#fafafa" stroke="#bbb"/>')
        if self.title:
            out.append(f'<text x="{L + pw / 2:.1f}" y="15" font-size="12" text-anchor="middle">{_esc(self.title)}</text>')
        for v in nice_ticks(x0, x1):
            if x0 <= v <= x1:
                px = float(X(v))
                out.append(f'<line x1="{_f(px)}" y1="{T + ph}" x2="{_f(px)}" y2="{T + ph + 4}" stroke="#666"/>')
                out.append(f'<text x="{_f(px)}" y="{T + ph + 15}" font-size="10" text-anchor="middle">{_tick_label(v)}</text>')
        for v in nice_ticks(y0, y1):
            if y0 <= v <= y1:
                py = float(Y(v))
                out.append(f'<line x1="{L - 4}" y1="{_f(py)}" x2="{L}" y2="{_f(py)}" stroke="#666"/>')
                out.append(f'<line x1="{L}" y1="{_f(py)}" x2="{L + pw}" y2="{_f(py)}" stroke="#eee"/>')
                out.append(f'<text x="{L - 6}" y="{_f(py + 3)}" font-size="10" text-anchor="end">{_tick_label(v)}</text>')
        if self.xlabel:
            out.append(f'<text x="{L + pw / 2:.1f}" y="{H - 4}" font-size="11" text-anchor="middle">{_esc(self.xlabel)}</text>')
        if self.ylabel:
            out.append(f'<text x="12" y="{T + ph / 2:.1f}" font-size="11" text-anchor="middle" transform="rotate(-90 12 {T + ph / 2:.1f})">{_esc(self.ylabel)}</text>')
        clip = f"c{next(_CLIP_IDS)}"
        out.append(f'<clipPath id="{clip}"><rect x="{L}" y="{T}" width="{pw}" height="{ph}"/></clipPath>')
        body = []
        for v, color, dash, width in self.vlines:
            px = _f(float(X(v)))
            d = f' stroke-dasharray="{dash}"' if dash else ""
            body.append(f'<line x1="{px}" y1="{T}" x2="{px}" y2="{T + ph}" stroke="{color}" stroke-width="{width}"{d}/>')
        for v, color, dash, label in self.hlines:
            py = _f(float(Y(v)))
            body.append(f'<line x1="{L}" y1="{py}" x2="{L + pw}" y2="{py}" stroke="{color}" stroke-dasharray="{dash}"/>')
            if label:
                body.append(f'<text x="{L + pw - 3}" y="{_f(float(Y(v)) - 3)}" font-size="10" text-anchor="end" style="fill:{color}">{_esc(label)}</text>')
        for x, y, color, width, dash, opacity in self.lines:
            pts = " ".join(f"{_f(a)},{_f(b)}" for a, b in zip(X(x), Y(y)))
            d = f' stroke-dasharray="{dash}"' if dash else ""
            o = f' stroke-opacity="{opacity}"' if opacity < 1 else ""
            body.append(f'<polyline points="{pts}" fill="none" stroke="{color}" stroke-width="{width}"{d}{o}/>')
        for x, y, color, shape, size in self.points:
            px, py = float(X(x)), float(Y(y))
            if shape == "cross":
                body.append(f'<path d="M{_f(px - size)} {_f(py - size)}L{_f(px + size)} {_f(py + size)}M{_f(px - size)} {_f(py + size)}L{_f(px + size)} {_f(py - size)}" stroke="{color}" stroke-width="2"/>')
            else:
                body.append(f'<circle cx="{_f(px)}" cy="{_f(py)}" r="{size}" fill="{color}" stroke="#000" stroke-width="0.5"/>')
        out.append(f'<g clip-path="url(#{clip})">' + "".join(body) + "</g>")
        out.append("</svg>")
        return "".join(out)


def _legend(items: list[tuple[str, str]]) -> str:
    spans = "".join(f'<span><i class="sw" style="background:{c}"></i>{_esc(label)}</span>' for label, c in items)
    return f'<div class="legend">{spans}</div>'


def _figure(fid: str, caption: str, panels: list[str], legend: list[tuple[str, str]] | None = None, note: str = "") -> str:
    body = '<div class="panels">' + "".join(panels) + "</div>"
    leg = _legend(legend) if legend else ""
    extra = f"<p class=\"none\">{_esc(note)}</p>" if note else ""
    return f'<figure id="{fid}">{body}{leg}{extra}<figcaption>{caption}</figcaption></figure>'


def _stable_ids(text: str) -> str:
    """clipPath ids from the process-wide counter differ between reports: renumber them in order of appearance."""
    import re

    mapping: dict[str, str] = {}

    def sub(m):
        key = m.group(1)
        if key not in mapping:
            mapping[key] = f"k{len(mapping)}"
        return m.group(0).replace(key, mapping[key])

    return re.sub(r'(?:id="|url\(#)(c\d+)', sub, text)


def viridis(v: float) -> str:
    """A viridis-like colour for v in [0, 1] (piecewise linear through 5 anchors)."""
    anchors = [(68, 1, 84), (59, 82, 139), (33, 145, 140), (94, 201, 98), (253, 231, 37)]
    v = min(max(float(v), 0.0), 1.0) * (len(anchors) - 1)
    i = min(int(v), len(anchors) - 2)
    f = v - i
    c = [round(a + f * (b - a)) for a, b in zip(anchors[i], anchors[i + 1])]
    return "#%02x%02x%02x" % tuple(c)


# --------------------------------------------------------------------------- the figures


def _demo_color(i: int) -> str:
    return PALETTE[i % len(PALETTE)]


def fig_msv(art: Path, demos: pd.DataFrame) -> str:
    der = pd.read_parquet(art / "derivatives.parquet")
    cand = pd.read_parquet(art / "candidates.parquet")
    meta = read_metadata(art / "candidates.parquet")
    source = meta.get("source", "cmd_ee")
    col = "msv_cmd_ee" if source == "cmd_ee" and "msv_cmd_ee" in der.columns else "msv_ee"
    thresholds = meta.get("thresholds", {})
    panels = []
    for d in sorted(der.demo.unique()):
        g = der[der.demo == d].sort_values("t")
        p = Panel(f"demo {int(d)}", "t [s]", f"{col} [m²/s²]", width=370, height=200)
        p.line(g.t, g[col], "#1f77b4", 1.2)
        th = thresholds.get(str(int(d)), {})
        peak = float(np.nanmax(g[col].to_numpy())) if len(g) else 1.0
        if th and math.isfinite(th.get("ck", float("nan"))) and peak > 2.5 * th["ck"] > 0:
            p.ylim = (0.0, 2.5 * float(th["ck"]))  # the thresholds readable; the peaks are cut
        if th:
            p.hline(th.get("c", float("nan")), "#2ca02c", "4 3", "c")
            p.hline(th.get("ck", float("nan")), "#d62728", "6 3", "c·k" + (" (fallback)" if th.get("fallback") else ""))
        for _, r in cand[cand.demo == d].iterrows():
            p.vline(float(r.t), "#ff7f0e" if r.kind == "begin" else "#9467bd", "2 2", 1.0)
        panels.append(p.svg())
    caption = (
        f"<b>Thesis Fig 4-3.</b> Mean squared velocity ({_esc(col)}, segment source '{_esc(source)}') per demo, "
        "with the thresholds c (green) and c·k (red) and the candidate segment markers (begin orange, end purple); "
        "the y axis is cut at 2.5·c·k so the thresholds stay readable."
    )
    return _figure("fig-4-3", caption, panels, [("MSV", "#1f77b4"), ("c", "#2ca02c"), ("c·k", "#d62728"), ("candidate begin", "#ff7f0e"), ("candidate end", "#9467bd")])


def _joint_names(demos: pd.DataFrame, canonical: pd.DataFrame) -> list[str]:
    skip = {"demo", "t", "tau", "group", "n_demos", "tactile", "speed"}
    return [c for c in canonical.columns if c not in skip and not c.startswith(("ee_", "rel_", "O_", "obj_", "cmd_")) and c in demos.columns]


def fig_averages(art: Path, demos: pd.DataFrame) -> str:
    canonical = pd.read_parquet(art / "canonical.parquet")
    aligned = pd.read_parquet(art / "aligned.parquet")
    joints = _joint_names(demos, canonical)
    canon = canonical[canonical.group == canonical.group.iloc[0]].sort_values("tau")
    by_demo = {int(d): g.sort_values("t") for d, g in demos.groupby("demo")}
    # the joint that moves most across the demos: the one where averaging matters (tracked
    # points have no joints: the hand coordinate that moves most)
    unit = "rad" if joints else "m"
    joint = max(joints or ["ee_x", "ee_y", "ee_z"], key=lambda j: (float(np.ptp(demos[j].to_numpy())), j))
    n_min = min(len(g) for g in by_demo.values())
    straight = np.mean([g[joint].to_numpy()[:n_min] for g in by_demo.values()], axis=0)
    t_straight = next(iter(by_demo.values())).t.to_numpy()[:n_min]
    u = np.linspace(0, 1, MAX_POINTS)
    uniform_each = {d: np.interp(u, (g.t.to_numpy() - g.t.iloc[0]) / max(np.ptp(g.t.to_numpy()), 1e-9), g[joint].to_numpy()) for d, g in by_demo.items()}
    uniform = np.mean(list(uniform_each.values()), axis=0)
    p1 = Panel("straight average (same t)", "t [s]", f"{joint} [{unit}]")
    p2 = Panel("uniform-length average", "normalised time", f"{joint} [{unit}]")
    p3 = Panel("aligned average (canonical)", "τ [s]", f"{joint} [{unit}]")
    for i, (d, g) in enumerate(by_demo.items()):
        p1.line(g.t, g[joint], _demo_color(i), 1.0, opacity=0.45)
        p2.line(u, uniform_each[d], _demo_color(i), 1.0, opacity=0.45)
        a = aligned[aligned.demo == d].sort_values("tau")
        p3.line(a.tau, a[joint], _demo_color(i), 1.0, opacity=0.45)
    p1.line(t_straight, straight, "#000", 2.2)
    p2.line(u, uniform, "#000", 2.2)
    p3.line(canon.tau, canon[joint], "#000", 2.2)
    caption = (
        f"<b>Thesis Figs 4-1, 4-2 and 5-7.</b> {'Joint' if joints else 'Hand coordinate'} '{_esc(joint)}' of every demo (thin, coloured) and their average (black): "
        "straight average at equal time (over the shortest demo), average after stretching every demo to the same length, "
        "and the average after aligning the demos on their segment markers."
    )
    return _figure("fig-4-1", caption, [p1.svg(), p2.svg(), p3.svg()], [("demos", "#aaa"), ("average", "#000")])


def fig_markers(art: Path, demos: pd.DataFrame) -> str:
    cand = pd.read_parquet(art / "candidates.parquet")
    markers = pd.read_parquet(art / "markers.parquet")
    ids = sorted(int(d) for d in demos.demo.unique())
    t_max = float(demos.t.max())
    W, row, L, R, top = 1100, 34, 70, 20, 10
    H = top + row * len(ids) + 34
    pw = W - L - R

    def X(t):
        return L + t / max(t_max, 1e-9) * pw

    out = [f'<svg width="{W}" height="{H}" viewBox="0 0 {W} {H}" role="img">']
    for i, d in enumerate(ids):
        y = top + row * i + row / 2
        t_end = float(demos[demos.demo == d].t.max())
        out.append(f'<text x="{L - 8}" y="{_f(y + 4)}" font-size="11" text-anchor="end">demo {d}</text>')
        out.append(f'<line x1="{L}" y1="{_f(y)}" x2="{_f(X(t_end))}" y2="{_f(y)}" stroke="#999"/>')
        for _, m in markers[markers.demo == d].iterrows():
            out.append(f'<rect x="{_f(X(m.begin_t))}" y="{_f(y - 7)}" width="{_f(max(X(m.end_t) - X(m.begin_t), 0.5))}" height="14" fill="#2ca02c" fill-opacity="0.25" stroke="#2ca02c"/>')
        for _, c in cand[cand.demo == d].iterrows():
            col = "#ff7f0e" if c.kind == "begin" else "#9467bd"
            out.append(f'<line x1="{_f(X(c.t))}" y1="{_f(y - 12)}" x2="{_f(X(c.t))}" y2="{_f(y - 3)}" stroke="{col}" stroke-width="1.5"/>')
        for _, m in markers[markers.demo == d].iterrows():
            for t in (m.begin_t, m.end_t):
                out.append(f'<line x1="{_f(X(t))}" y1="{_f(y - 2)}" x2="{_f(X(t))}" y2="{_f(y + 12)}" stroke="#000" stroke-width="2"/>')
    ybase = top + row * len(ids) + 4
    out.append(f'<line x1="{L}" y1="{ybase}" x2="{L + pw}" y2="{ybase}" stroke="#666"/>')
    for v in nice_ticks(0, t_max, 10):
        out.append(f'<line x1="{_f(X(v))}" y1="{ybase}" x2="{_f(X(v))}" y2="{ybase + 4}" stroke="#666"/>')
        out.append(f'<text x="{_f(X(v))}" y="{ybase + 15}" font-size="10" text-anchor="middle">{_tick_label(v)}</text>')
    out.append(f'<text x="{L + pw / 2}" y="{H - 3}" font-size="11" text-anchor="middle">t [s]</text>')
    out.append("</svg>")
    n_c, n_m = len(cand), 2 * len(markers)
    caption = (
        f"<b>Thesis Fig 5-6.</b> Candidate markers ({n_c}; short ticks above the line, begin orange, end purple) and the chosen "
        f"markers ({n_m}; black ticks below) with the chosen segments shaded, one timeline per demo."
    )
    return _figure("fig-5-6", caption, ["".join(out)], [("candidate begin", "#ff7f0e"), ("candidate end", "#9467bd"), ("chosen marker", "#000"), ("chosen segment", "#2ca02c")])


def fig_frames(art: Path, demos: pd.DataFrame) -> str:
    aligned = pd.read_parquet(art / "aligned.parquet")
    panels = []
    first = demos.sort_values("t").groupby("demo").first()
    for a, b in (("x", "y"), ("x", "z")):
        pa_ = Panel(f"absolute frame ({a}-{b})", f"ee_{a} [m]", f"ee_{b} [m]", equal=True)
        po = Panel(f"object frame ({a}-{b})", f"rel_{a} [m]", f"rel_{b} [m]", equal=True)
        for i, (d, g) in enumerate(aligned.groupby("demo")):
            g = g.sort_values("tau")
            pa_.line(g[f"ee_{a}"], g[f"ee_{b}"], _demo_color(i), 1.2)
            po.line(g[f"rel_{a}"], g[f"rel_{b}"], _demo_color(i), 1.2)
            if d in first.index and f"O_{a}" in first.columns:
                pa_.point(float(first.loc[d, f"O_{a}"]), float(first.loc[d, f"O_{b}"]), _demo_color(i), "cross", 4)
        po.point(0.0, 0.0, "#000", "cross", 5)
        panels += [pa_.svg(), po.svg()]
    caption = (
        "<b>Thesis Fig 6-4.</b> The demos' aligned end-effector paths in the absolute frame (crosses: each demo's object point) "
        "and in the object's frame (relative to the object point, the cross at the origin), projected on x-y and x-z."
    )
    return _figure("fig-6-4", caption, panels, [(f"demo {i}", _demo_color(i)) for i in range(aligned.demo.nunique())])


def fig_objectivity(art: Path) -> str:
    obj = pd.read_parquet(art / "objectivity.parquet").sort_values("tau")
    p1 = Panel("variances", "τ [s]", "σ [m]")
    p1.line(obj.tau, obj.sigma_abs, "#1f77b4", 1.6)
    p1.line(obj.tau, obj.sigma_obj, "#d62728", 1.6)
    p2 = Panel("objectivity", "τ [s]", "Υ")
    p2.ylim = (0.0, 1.0)
    p2.line(obj.tau, obj.upsilon, "#2ca02c", 1.8)
    caption = (
        "<b>Thesis Fig 6-5.</b> The spread of the demos in the absolute frame (σ<sub>abs</sub>) and in the object's frame "
        "(σ<sub>obj</sub>), and the objectivity Υ = σ<sub>abs</sub>/(σ<sub>abs</sub>+σ<sub>obj</sub>) on canonical time."
    )
    return _figure("fig-6-5", caption, [p1.svg(), p2.svg()], [("σ_abs", "#1f77b4"), ("σ_obj", "#d62728"), ("Υ", "#2ca02c")])


def fig_blend(art: Path, skill) -> tuple[str, list[str]]:
    from pipelines.plan import make_plan

    O = skill.points.mean(axis=0)
    plan = make_plan(skill, O)
    df = plan.table.to_pandas()
    colors = {"x_abs": "#1f77b4", "x_obj": "#d62728", "x_final": "#2ca02c"}
    panels = []
    for a, b in (("x", "y"), ("x", "z")):
        p = Panel(f"{a}-{b} projection", f"{a} [m]", f"{b} [m]", equal=True)
        for k, c in colors.items():
            p.line(df[f"{k}_{a}"], df[f"{k}_{b}"], c, 1.6, dash="5 3" if k == "x_obj" else None)
        p.point(float(O["xyz".index(a)]), float(O["xyz".index(b)]), "#000", "cross", 5)
        panels.append(p.svg())
    p = Panel("height on canonical time", "τ [s]", "z [m]")
    for k, c in colors.items():
        p.line(df.tau, df[f"{k}_z"], c, 1.6, dash="5 3" if k == "x_obj" else None)
    p.hline(float(O[2]), "#000", "2 3", "object z")
    panels.append(p.svg())
    caption = (
        "<b>Thesis Figs 6-6 and 6-7.</b> For a new object point (the centroid of the demos' object points, "
        f"({O[0]:.4f}, {O[1]:.4f}, {O[2]:.4f}) m, cross): the joint-RBF path x<sub>abs</sub>, the objective path x<sub>obj</sub> "
        "and the path blended by Υ, x<sub>final</sub>."
    )
    return _figure("fig-6-6", caption, panels, [("x_abs (joint RBF)", colors["x_abs"]), ("x_obj (objective)", colors["x_obj"]), ("x_final (blend)", colors["x_final"])]), list(plan.warnings)


def grid_errors(skill, points: np.ndarray) -> np.ndarray:
    """Contact error [m] of the joint RBF alone at each object point: the same as
    contact_error(skill, plan_ee(skill, O, 'joint_rbf')[0], O), computed at the contact frame
    only and for all points at once (plan_ee builds a full plan per point: seconds for a grid)."""
    from pipelines.evaluate_plans import contact_knot
    from pipelines.plan import PlanParams

    ip = skill.interpolators(PlanParams(blend="absolute"))["joints"]
    T, nj = len(skill.tau), len(skill.joint_names)
    k = int(np.argmin(np.abs(skill.tau - contact_knot(skill))))
    if ip.constant:
        vals = np.repeat(ip.values.mean(axis=0)[None], len(points), axis=0)
    else:
        vals = ip.rbf(ip.span.coordinates(points))
    q = skill.robot.clip(vals.reshape(len(points), T, nj)[:, k, :])
    ee = np.atleast_2d(skill.robot.fk(q))
    return np.linalg.norm(ee - points, axis=1)


def fig_error_map(art: Path, skill) -> str:
    from pipelines.evaluate_plans import grid
    from pipelines.plan import Span

    g = grid(skill)
    err = grid_errors(skill, g.points)
    span = Span.of(skill.points)
    zg = span.coordinates(g.points)
    zd = span.coordinates(skill.points)
    if span.rank < 2:  # a line of object points: the map is a strip
        zg = np.column_stack([zg[:, 0] if span.rank else np.zeros(len(zg)), np.zeros(len(zg))])
        zd = np.column_stack([zd[:, 0] if span.rank else np.zeros(len(zd)), np.zeros(len(zd))])
    else:
        zg, zd = zg[:, :2], zd[:, :2]
    e_mm = err * 1000.0
    lo, hi = float(np.min(e_mm)), float(np.max(e_mm))
    W, H, L, R, T, B = 560, 460, 60, 110, 14, 40
    pw, ph = W - L - R, H - T - B
    x0, x1 = float(zg[:, 0].min()), float(zg[:, 0].max())
    y0, y1 = float(zg[:, 1].min()), float(zg[:, 1].max())
    rx, ry = max(x1 - x0, 1e-6), max(y1 - y0, 1e-6)
    s = max(rx / pw, ry / ph) * 1.08
    cx, cy = 0.5 * (x0 + x1), 0.5 * (y0 + y1)
    x0, x1, y0, y1 = cx - 0.5 * s * pw, cx + 0.5 * s * pw, cy - 0.5 * s * ph, cy + 0.5 * s * ph

    def X(v):
        return L + (v - x0) / (x1 - x0) * pw

    def Y(v):
        return T + ph - (v - y0) / (y1 - y0) * ph

    # square side: about the typical spacing of the scattered grid points
    side_m = math.sqrt(rx * max(ry, rx * 0.05) / max(len(zg), 1))
    side = max(4.0, min(28.0, side_m / s))
    out = [f'<svg width="{W}" height="{H}" viewBox="0 0 {W} {H}" role="img">']
    out.append(f'<rect x="{L}" y="{T}" width="{pw}" height="{ph}" fill="#fafafa" stroke="#bbb"/>')
    order = np.lexsort((zg[:, 0], zg[:, 1]))
    for i in order:
        v = (e_mm[i] - lo) / (hi - lo) if hi > lo else 0.5
        stroke = ' stroke="#fff" stroke-width="0.4"' if g.inside[i] else ' stroke="#555" stroke-width="0.6"'
        out.append(f'<rect x="{_f(X(zg[i, 0]) - side / 2)}" y="{_f(Y(zg[i, 1]) - side / 2)}" width="{_f(side)}" height="{_f(side)}" fill="{viridis(v)}"{stroke}/>')
    for z in zd:
        px, py, r = X(z[0]), Y(z[1]), 6
        out.append(f'<path d="M{_f(px - r)} {_f(py - r)}L{_f(px + r)} {_f(py + r)}M{_f(px - r)} {_f(py + r)}L{_f(px + r)} {_f(py - r)}" stroke="#e00" stroke-width="2.5"/>')
    for v in nice_ticks(x0, x1):
        if x0 <= v <= x1:
            out.append(f'<text x="{_f(X(v))}" y="{T + ph + 14}" font-size="10" text-anchor="middle">{_tick_label(v)}</text>')
    for v in nice_ticks(y0, y1):
        if y0 <= v <= y1:
            out.append(f'<text x="{L - 5}" y="{_f(Y(v) + 3)}" font-size="10" text-anchor="end">{_tick_label(v)}</text>')
    out.append(f'<text x="{L + pw / 2}" y="{H - 6}" font-size="11" text-anchor="middle">first axis of the object points\' plane [m]</text>')
    out.append(f'<text x="12" y="{T + ph / 2}" font-size="11" text-anchor="middle" transform="rotate(-90 12 {T + ph / 2})">second axis [m]</text>')
    # colour scale
    bx, by, bw, bh, n = L + pw + 22, T + 10, 18, ph - 40, 40
    for j in range(n):
        out.append(f'<rect x="{bx}" y="{_f(by + bh - (j + 1) * bh / n)}" width="{bw}" height="{_f(bh / n + 0.5)}" fill="{viridis((j + 0.5) / n)}"/>')
    out.append(f'<rect x="{bx}" y="{by}" width="{bw}" height="{bh}" fill="none" stroke="#555"/>')
    for v in nice_ticks(lo, hi, 5):
        if lo <= v <= hi and hi > lo:
            py = by + bh - (v - lo) / (hi - lo) * bh
            out.append(f'<line x1="{bx + bw}" y1="{_f(py)}" x2="{bx + bw + 4}" y2="{_f(py)}" stroke="#555"/>')
            out.append(f'<text x="{bx + bw + 6}" y="{_f(py + 3)}" font-size="10">{_tick_label(v)}</text>')
    out.append(f'<text x="{bx}" y="{by + bh + 16}" font-size="11">error [mm]</text>')
    out.append("</svg>")
    caption = (
        f"<b>Thesis Fig 6-3.</b> Error map: the contact error of the joint RBF alone (end effector at the contact marker to the "
        f"object point) at {len(zg)} object points in the plane of the demos' object points, {int(g.inside.sum())} inside their hull "
        f"(white edges) and {int((~g.inside).sum())} up to 20% beyond it (dark edges); red crosses: the demos. "
        f"Error {lo:.3f} to {hi:.3f} mm (median {float(np.median(e_mm)):.3f} mm)."
    )
    return _figure("fig-6-3", caption, ["".join(out)])


# --------------------------------------------------------------------------- tables


def format_value(v) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, (int, np.integer)):
        return str(int(v))
    if isinstance(v, (float, np.floating)):
        return f"{float(v):.6g}" if math.isfinite(v) else str(v)
    if v is None:
        return "none"
    if isinstance(v, (dict, list)):
        return json.dumps(v, sort_keys=True, default=str)
    return str(v)


def _kv_table(rows: dict, caption: str) -> str:
    if not rows:
        return f'<p class="none">{_esc(caption)}: none</p>'
    body = "".join(
        f'<tr><td>{_esc(k)}</td><td class="{"num" if isinstance(v, (int, float)) and not isinstance(v, bool) else ""}">{_esc(format_value(v))}</td></tr>'
        for k, v in sorted(rows.items(), key=lambda kv: str(kv[0]))
    )
    return f'<table><tr><th>{_esc(caption)}</th><th>value</th></tr>{body}</table>'


def _flatten(d: dict, prefix: str = "") -> dict:
    out = {}
    for k, v in d.items():
        key = f"{prefix}{k}"
        if isinstance(v, dict):
            out.update(_flatten(v, key + "."))
        else:
            out[key] = v
    return out


# --------------------------------------------------------------------------- the report


def build_html(artifacts: Path, name: str, params: dict | None = None, timings: dict | None = None, warnings: list[str] | None = None) -> str:
    from pipelines.plan import Skill

    art = Path(artifacts)
    demos = pd.read_parquet(art / "demos.parquet")
    skill = Skill.load(art) if Skill.plannable(art) else None
    metrics = json.loads((art / "metrics.json").read_text()) if (art / "metrics.json").is_file() else {}
    figures = [fig_msv(art, demos), fig_averages(art, demos), fig_markers(art, demos), fig_frames(art, demos), fig_objectivity(art)]
    plan_warnings: list[str] = []
    if skill is not None:
        blend_fig, plan_warnings = fig_blend(art, skill)
        figures += [blend_fig, fig_error_map(art, skill)]
    else:
        figures.append('<p class="none" id="no-plans">Tracked points, no robot joints: no plans, so no blend figure and no error map (thesis Figs 6-3, 6-6, 6-7).</p>')
    artifact_warnings = list(read_metadata(art / "candidates.parquet").get("warnings", []) or [])
    # learn passes the stages' warnings, which hold the candidates' ones too: each line once
    all_warnings = list(dict.fromkeys(list(warnings or []) + artifact_warnings + [f"plan for the centroid: {w}" for w in plan_warnings]))
    warn_html = "<ul>" + "".join(f"<li>{_esc(w)}</li>" for w in all_warnings) + "</ul>" if all_warnings else '<p class="none">none</p>'
    timing_rows = {k: (f"{float(v):.3f} s" if isinstance(v, (int, float)) else v) for k, v in (timings or {}).items()}
    if timing_rows:
        total = sum(float(v) for v in (timings or {}).values() if isinstance(v, (int, float)))
        timing_rows["total"] = f"{total:.3f} s"
    n_demos = demos.demo.nunique()
    parts = [
        "<!DOCTYPE html>",
        '<html lang="en"><head><meta charset="utf-8">',
        f"<title>Skill report: {_esc(name)}</title>",
        f"<style>{CSS}</style></head><body>",
        f"<h1>Skill report: {_esc(name)}</h1>",
        (f"<p>{n_demos} demos, {len(skill.joint_names)} joints, robot '{_esc(skill.robot.robot_type if hasattr(skill.robot, 'robot_type') else '')}'; " if skill is not None else f"<p>{n_demos} demos of tracked points (no robot); ")
        + f"artifacts folder '{_esc(art.name)}'.</p>",
        "<h2>Metrics</h2>",
        f'<div id="metrics">{_kv_table(metrics, "metric")}</div>',
        "<h2>Figures</h2>",
        *figures,
        "<h2>Run</h2>",
        f'<div id="params"><h3>Parameters</h3>{_kv_table(_flatten(params or {}), "parameter")}</div>',
        f'<div id="timings"><h3>Stage timings</h3>{_kv_table(timing_rows, "stage")}</div>',
        f'<div id="warnings"><h3>Warnings</h3>{warn_html}</div>',
        "</body></html>",
    ]
    return _stable_ids("\n".join(parts) + "\n")


def write_report(artifacts: Path, out: Path, name: str, params: dict | None = None, timings: dict | None = None, warnings: list[str] | None = None) -> Path:
    """Write the self-contained HTML report of the artifacts at `out` (atomically) and return it."""
    return write_text_atomic(build_html(Path(artifacts), name, params, timings, warnings), out)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m pipelines.report", description="Write the HTML report of a run's artifacts.")
    parser.add_argument("artifacts", type=Path)
    parser.add_argument("--out", type=Path, default=None, help="default ARTIFACTS/report.html")
    parser.add_argument("--name", default=None, help="default: the artifacts folder's name")
    args = parser.parse_args(argv)
    out = write_report(args.artifacts, args.out or args.artifacts / "report.html", args.name or args.artifacts.resolve().name)
    print(out)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
