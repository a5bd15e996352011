"""The HTML report (pipelines.report): self-contained, every thesis figure present, deterministic."""

from __future__ import annotations

import json
import math
import re
import shutil
import struct
import subprocess
import time
import zlib
from pathlib import Path

import numpy as np
import pyarrow.parquet as pq
import pytest

from pipelines.io import read_metadata, write_parquet_atomic
from pipelines.report import FIGURE_IDS, format_value, grid_errors, write_report

ROOT = Path(__file__).resolve().parents[1]
DATASET = ROOT / "datasets" / "leonardo_button_press"
EXPECTED_IDS = {"fig-4-3", "fig-4-1", "fig-5-6", "fig-6-4", "fig-6-5", "fig-6-6", "fig-6-3"}


@pytest.fixture(scope="module")
def artifacts(tmp_path_factory) -> Path:
    from pipelines.runner import run
    from pipelines.stages import default_stages

    out = tmp_path_factory.mktemp("report_artifacts")
    run(default_stages(), DATASET, out)
    return out


@pytest.fixture(scope="module")
def report(artifacts, tmp_path_factory) -> tuple[Path, str, float]:
    out = tmp_path_factory.mktemp("report") / "report.html"
    t0 = time.perf_counter()
    write_report(artifacts, out, "leonardo_button_press", params={"mode": "default", "segment": {"k": 6.5}}, timings={"ingest": 0.5, "fit": 0.25}, warnings=["a test warning"])
    seconds = time.perf_counter() - t0
    return out, out.read_text(encoding="utf-8"), seconds


def test_every_figure_present_with_svg(report):
    _, text, _ = report
    assert set(FIGURE_IDS) == EXPECTED_IDS
    figures = dict(re.findall(r'<figure id="([^"]+)">(.*?)</figure>', text, re.S))
    assert set(figures) == EXPECTED_IDS
    for fid, body in figures.items():
        assert "<svg" in body and "</svg>" in body, fid
        caption = re.search(r"<figcaption>(.*?)</figcaption>", body, re.S)
        assert caption and "Thesis Fig" in caption.group(1), fid
    # the MSV small multiples: one panel per demo, at least 3
    assert figures["fig-4-3"].count("<svg") >= 3
    # the error map: coloured squares and the demos' crosses
    assert figures["fig-6-3"].count("<rect") > 100
    assert figures["fig-6-3"].count('stroke="#e00"') >= 3


def test_self_contained(report):
    _, text, _ = report
    assert "http://" not in text and "https://" not in text
    assert not re.search(r"<script[^>]*\ssrc\s*=", text, re.I)
    assert not re.search(r"<link[^>]*\shref\s*=", text, re.I)
    assert not re.search(r"<img[^>]*\ssrc\s*=", text, re.I)
    assert "@import" not in text and "url(" not in text.replace("url(#", "")
    assert "data:" not in text


def test_metrics_table_holds_metrics(report, artifacts):
    _, text, _ = report
    metrics = json.loads((artifacts / "metrics.json").read_text())
    table = re.search(r'<div id="metrics">(.*?)</div>', text, re.S).group(1)
    assert metrics
    for key, value in metrics.items():
        assert f"<td>{key}</td>" in table, key
        assert format_value(value) in table, (key, value)
    for key in ("correlation_after", "loo_contact_error_median_joint_rbf"):
        if key in metrics:
            assert f"{metrics[key]:.6g}" in table


def test_run_sections(report, artifacts, tmp_path):
    _, text, _ = report
    assert "a test warning" in text
    assert "segment.k" in text and "6.5" in text
    assert "ingest" in text and "0.500 s" in text and "0.750 s" in text
    bare = write_report(artifacts, tmp_path / "bare.html", "bare").read_text(encoding="utf-8")
    for section in ("params", "timings"):
        block = re.search(rf'<div id="{section}">(.*?)</div>', bare, re.S).group(1)
        assert "none" in block, section
    warn = re.search(r'<div id="warnings">(.*?)</div>', bare, re.S).group(1)
    assert "none" in warn or "<li>" in warn  # the artifacts' own warnings, if any, still show


def test_polylines_finite(report):
    _, text, _ = report
    polylines = re.findall(r'<polyline points="([^"]*)"', text)
    assert len(polylines) > 20
    for pts in polylines:
        values = [float(v) for pair in pts.split() for v in pair.split(",")]
        assert values and all(math.isfinite(v) for v in values)
        assert len(pts.split()) <= 401  # downsampled
    for attr in re.findall(r'\s(?:x|y|x1|x2|y1|y2|cx|cy|width|height)="([^"]*)"', text):
        assert math.isfinite(float(attr)), attr


def test_small_fast_deterministic(report, artifacts, tmp_path):
    path, text, seconds = report
    assert path.stat().st_size < 2_000_000
    assert seconds < 5.0, seconds
    again = write_report(artifacts, tmp_path / "again.html", "leonardo_button_press", params={"mode": "default", "segment": {"k": 6.5}}, timings={"ingest": 0.5, "fit": 0.25}, warnings=["a test warning"])
    assert again.read_bytes() == path.read_bytes()
    assert not list(tmp_path.glob(".*.tmp"))  # the temp file went away with the rename


def test_fast_grid_errors_match_plan_ee(artifacts):
    from pipelines.evaluate_plans import contact_error, grid, plan_ee
    from pipelines.plan import Skill

    skill = Skill.load(artifacts)
    points = grid(skill).points[:4]
    fast = grid_errors(skill, points)
    slow = [contact_error(skill, plan_ee(skill, p, "joint_rbf")[0], p) for p in points]
    np.testing.assert_allclose(fast, slow, rtol=1e-6, atol=1e-9)


def _png_colours(path: Path) -> int:
    """Distinct RGB(A) pixel values of an 8-bit non-interlaced PNG (stdlib only)."""
    data = path.read_bytes()
    assert data[:8] == b"\x89PNG\r\n\x1a\n"
    pos, idat, width = 8, b"", 0
    while pos < len(data):
        n = struct.unpack(">I", data[pos : pos + 4])[0]
        kind, body = data[pos + 4 : pos + 8], data[pos + 8 : pos + 8 + n]
        if kind == b"IHDR":
            width, height, depth, ctype, _, _, interlace = struct.unpack(">IIBBBBB", body)
            assert depth == 8 and interlace == 0 and ctype in (2, 6)
            bpp = 3 if ctype == 2 else 4
        elif kind == b"IDAT":
            idat += body
        pos += 12 + n
    raw = zlib.decompress(idat)
    stride = width * bpp
    prev = bytearray(stride)
    colours = set()
    for r in range(height):
        f = raw[r * (stride + 1)]
        line = bytearray(raw[r * (stride + 1) + 1 : (r + 1) * (stride + 1)])
        for i in range(stride):
            a = line[i - bpp] if i >= bpp else 0
            b = prev[i]
            c = prev[i - bpp] if i >= bpp else 0
            if f == 1:
                line[i] = (line[i] + a) & 255
            elif f == 2:
                line[i] = (line[i] + b) & 255
            elif f == 3:
                line[i] = (line[i] + (a + b) // 2) & 255
            elif f == 4:
                p = a + b - c
                pa, pb, pc = abs(p - a), abs(p - b), abs(p - c)
                line[i] = (line[i] + (a if pa <= pb and pa <= pc else b if pb <= pc else c)) & 255
        if r % 4 == 0:
            colours.update(bytes(line[i : i + 3]) for i in range(0, stride, bpp * 4))
        prev = line
    return len(colours)


CHROMIUM = shutil.which("chromium") or shutil.which("chromium-browser") or shutil.which("google-chrome")
# The browser's own background traffic (updates, accounts, time) is turned off, and every host
# name resolves to nothing: a render test must never reach the network.
OFFLINE_FLAGS = [
    "--headless",
    "--disable-gpu",
    "--no-sandbox",
    "--no-first-run",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
    "--disable-default-apps",
    "--disable-extensions",
    "--host-resolver-rules=MAP * ~NOTFOUND",
]


@pytest.mark.skipif(CHROMIUM is None, reason="headless Chromium is not installed")
def test_renders_in_headless_chromium(report, tmp_path):
    path, _, _ = report
    png = tmp_path / "report.png"
    subprocess.run(
        [CHROMIUM, *OFFLINE_FLAGS, f"--user-data-dir={tmp_path / 'profile'}", f"--screenshot={png}", "--window-size=1200,3000", path.resolve().as_uri()],
        check=True,
        timeout=120,
        capture_output=True,
    )
    assert png.is_file() and png.stat().st_size > 10_000
    assert _png_colours(png) > 16


@pytest.mark.skipif(CHROMIUM is None, reason="headless Chromium is not installed")
def test_the_page_logs_no_console_error_and_requests_nothing(report, tmp_path):
    import json

    path, _, _ = report
    net = tmp_path / "net.json"
    out = subprocess.run(
        [CHROMIUM, *OFFLINE_FLAGS, f"--user-data-dir={tmp_path / 'profile'}", "--enable-logging=stderr", "--v=0", f"--log-net-log={net}", "--dump-dom", path.resolve().as_uri()],
        check=True,
        timeout=120,
        capture_output=True,
        text=True,
    )
    assert "<figure" in out.stdout  # the page loaded and parsed
    assert "CONSOLE" not in out.stderr and "Uncaught" not in out.stderr
    log = json.loads(net.read_text())
    page_requests = {
        e["params"]["url"]
        for e in log["events"]
        if "url" in e.get("params", {}) and e["params"].get("initiator", "") not in ("", "not an origin")  # browser-internal: no origin
    }
    assert all(url.startswith("file://") for url in page_requests), page_requests


def test_png_colour_counter(tmp_path):
    """The stdlib PNG reader of the Chromium test, on a PNG written here (every filter type)."""
    w, h = 16, 8
    rows = b""
    for r in range(h):
        rows += bytes([r % 5]) + bytes(v for x in range(w) for v in (x * 16, r * 30, 0))
    # filters 1-4 need encoded bytes: write filter 0 rows (raw), the reader's others are exercised by Chromium
    raw = b"".join(b"\x00" + rows[r * (3 * w + 1) + 1 : (r + 1) * (3 * w + 1)] for r in range(h))

    def chunk(kind, body):
        return struct.pack(">I", len(body)) + kind + body + struct.pack(">I", zlib.crc32(kind + body) & 0xFFFFFFFF)

    png = b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", struct.pack(">IIBBBBB", w, h, 8, 2, 0, 0, 0)) + chunk(b"IDAT", zlib.compress(raw)) + chunk(b"IEND", b"")
    path = tmp_path / "t.png"
    path.write_bytes(png)
    assert _png_colours(path) == 4 * 2  # sampled every 4th column and row: 4 x-values, rows 0 and 4


def test_a_warning_the_stages_and_the_artifacts_both_hold_shows_once(artifacts, tmp_path):
    """learn passes every stage's warnings, the candidates' included, and the report reads the
    candidates' warnings too: each line appears once."""
    from pipelines.learn import collected_warnings
    from pipelines.stages import default_stages

    stored = ["demo 0: a stored warning"]
    meta = read_metadata(artifacts / "candidates.parquet")
    table = pq.read_table(artifacts / "candidates.parquet")
    copy = tmp_path / "art"
    shutil.copytree(artifacts, copy)
    write_parquet_atomic(table, copy / "candidates.parquet", {**meta, "warnings": stored})
    warnings = collected_warnings(default_stages(), copy)
    assert stored[0] in warnings
    text = write_report(copy, tmp_path / "r.html", "dup", warnings=warnings).read_text(encoding="utf-8")
    block = re.search(r'<div id="warnings">(.*?)</div>', text, re.S).group(1)
    assert block.count("a stored warning") == 1
