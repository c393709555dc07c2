"""report.html: the report's blocks as one self-contained page that works offline.

plotly.js is embedded once (no CDN), the overlay PNGs are embedded as data URIs, and each
comparison gets interactive plots (lean, errors on log axes, the invariant's |drift| with the
work of inputs and friction subtracted) made from the stored trajectories. Links to the paper's
figures point at the PNGs next to the file (out/report/figures/).
"""

from __future__ import annotations

import base64
import html as _h
import re
from pathlib import Path

import numpy as np

from .. import metrics as mx

__all__ = ["render_html"]

_CSS = """
body{font-family:system-ui,-apple-system,Segoe UI,Roboto,sans-serif;max-width:1200px;margin:2em auto;padding:0 1em;color:#222}
table{border-collapse:collapse;margin:0.6em 0 1.2em;font-size:0.86em}
th,td{border:1px solid #ccc;padding:3px 7px;text-align:left;vertical-align:top}
th{background:#f2f2f2} td.pass{background:#d9f2d9;font-weight:bold} td.fail{background:#f8d0d0;font-weight:bold}
td.nocase{background:#f4f4dc} img{max-width:100%;border:1px solid #eee;margin:0.4em 0}
code,pre{background:#f6f6f6} pre{padding:0.6em;overflow-x:auto;font-size:0.85em}
details{margin:1em 0} summary{cursor:pointer;font-weight:bold}
"""

_COLORS = {"reference": "#999999", "kane": "#000000", "mujoco": "#ff7f0e", "pybullet": "#2ca02c",
           "pinocchio": "#d62728", "exudyn": "#9467bd", "drake": "#17becf"}
_DASH = {"reference": "solid", "kane": "solid", "mujoco": "dash", "pybullet": "dashdot",
         "pinocchio": "dot", "exudyn": "longdashdot", "drake": "longdash"}


def safe_url(url: str) -> bool:
    """A link the report may make clickable: http(s), an anchor, or a relative path; never a
    script (``javascript:``), a ``data:`` URL or any other scheme, nor a protocol-relative one."""
    u = _h.unescape(url).strip()
    if re.match(r"(?i)https?://", u):
        return True
    if u.startswith("//") or re.match(r"[A-Za-z][A-Za-z0-9+.-]*:", u) or any(ord(c) < 32 for c in u):
        return False
    return True


def _link(m) -> str:
    text, url = m.group(1), m.group(2)
    return f'<a href="{url}">{text}</a>' if safe_url(url) else f"{text} (<code>{url}</code>)"


def _inline(s: str) -> str:
    s = _h.escape(s)
    s = re.sub(r"`([^`]+)`", r"<code>\1</code>", s)
    s = re.sub(r"\[([^\]]+)\]\(([^)]+)\)", _link, s)
    return re.sub(r"\*\*([^*]+)\*\*", r"<b>\1</b>", s)


def _table(head, rows, verdict_col=None) -> str:
    out = ["<table><tr>" + "".join(f"<th>{_inline(str(x))}</th>" for x in head) + "</tr>"]
    for r in rows:
        cells = []
        for i, x in enumerate(r):
            cls = ""
            if verdict_col is not None and i in (verdict_col if isinstance(verdict_col, (set, tuple)) else {verdict_col}):
                cls = {"PASS": "pass", "FAIL": "fail", "YES": "pass", "NO": "fail"}.get(str(x), "nocase")
            cells.append(f'<td class="{cls}">{_inline(str(x))}</td>' if cls else f"<td>{_inline(str(x))}</td>")
        out.append("<tr>" + "".join(cells) + "</tr>")
    return "\n".join(out) + "</table>"


def _md(text: str) -> str:
    """The little Markdown the report uses: headings, pipe tables, code fences, paragraphs."""
    out, para, tab, code = [], [], [], None

    def flush():
        if para:
            out.append("<p>" + _inline(" ".join(para)) + "</p>")
            para.clear()
        if tab:
            rows = [[c.strip() for c in line.strip().strip("|").split("|")] for line in tab
                    if not re.match(r"^\|\s*-", line.strip())]
            out.append(_table(rows[0], rows[1:]))
            tab.clear()

    for line in text.splitlines():
        if code is not None:
            if line.startswith("```"):
                out.append("<pre>" + _h.escape("\n".join(code)) + "</pre>")
                code = None
            else:
                code.append(line)
            continue
        if line.startswith("```"):
            flush()
            code = []
        elif line.startswith("|"):
            if para:
                flush()
            tab.append(line)
        elif line.startswith("#"):
            flush()
            n = min(6, len(line) - len(line.lstrip("#")))
            out.append(f"<h{n}>{_inline(line.lstrip('#').strip())}</h{n}>")
        elif not line.strip():
            flush()
        else:
            if tab:
                flush()
            para.append(line)
    flush()
    if code is not None:
        out.append("<pre>" + _h.escape("\n".join(code)) + "</pre>")
    return "\n".join(out)


def _img(path: Path, alt: str) -> str:
    data = base64.b64encode(path.read_bytes()).decode()
    return f'<img alt="{_h.escape(alt)}" title="{_h.escape(alt)}" src="data:image/png;base64,{data}">'


def _thin(t, y, n=4000, upper: bool = False):
    """At most ~n points per trace: the min and max of each bin (keeps the envelope); with
    ``upper`` the max only (errors on log axes: their zero crossings are no information)."""
    if len(t) <= n:
        return t, y
    k = int(np.ceil(len(t) / (n // 2)))
    m = (len(t) // k) * k
    tt = t[:m].reshape(-1, k)
    yy = y[:m].reshape(-1, k)
    if upper:
        i = yy.argmax(axis=1)
        r = np.arange(tt.shape[0])
        return tt[r, i], yy[r, i]
    i_lo, i_hi = yy.argmin(axis=1), yy.argmax(axis=1)
    r = np.arange(tt.shape[0])
    first = np.minimum(i_lo, i_hi)
    second = np.maximum(i_lo, i_hi)
    ts = np.column_stack([tt[r, first], tt[r, second]]).ravel()
    ys = np.column_stack([yy[r, first], yy[r, second]]).ravel()
    return ts, ys


def _compare_plots(payload) -> str:
    import plotly.graph_objects as go
    from plotly.subplots import make_subplots

    ref, trajs, sc = payload["ref"], payload["trajs"], _h.escape(str(payload["scenario"]))  # plotly titles take HTML
    runs = [("reference", ref)] + list(trajs.items())

    def line(name, width=1.4):
        return dict(color=_COLORS.get(name, None), dash=_DASH.get(name, "solid"), width=3 if name == "reference" else width)

    from .. import models

    spec = models.get(ref.meta.get("model") or models.DEFAULT)
    lean, heading, path = spec.role("lean"), spec.role("heading"), spec.role("path")
    figs = []
    if lean:
        f = go.Figure()
        for name, tr in runs:
            t, y = _thin(tr.t, np.degrees(tr[lean]))
            f.add_trace(go.Scatter(x=t, y=y, name=name, mode="lines", line=line(name),
                                     opacity=0.6 if name == "reference" else 1.0))
        f.update_layout(title=f"{sc}: lean {lean} [deg], every engine on the reference (zoom with the mouse)",
                        xaxis_title="time t [s]", yaxis_title=f"lean {lean} [deg]", height=420)
        figs.append(f)

    panels = [(c, f"|{r} error| [rad]") for c, r in ((lean, "lean"), (heading, "heading")) if c]
    panels += [("path", "contact path error [m]")] if path else []
    if panels:
        f = make_subplots(rows=len(panels), cols=1, shared_xaxes=True, vertical_spacing=0.05,
                          subplot_titles=tuple(t for _, t in panels))
        for name, tr in trajs.items():
            es = mx.error_series(tr, ref)
            for row, (c, _) in enumerate(panels, start=1):
                t, yy = _thin(es["t"], np.abs(es[c]) + 1e-17, n=1500, upper=True)
                f.add_trace(go.Scatter(x=t, y=yy, name=name, mode="lines", line=line(name), legendgroup=name,
                                         showlegend=row == 1), row=row, col=1)
        for row in range(1, len(panels) + 1):
            f.update_yaxes(type="log", exponentformat="power", row=row, col=1)
        f.update_layout(title=f"{sc}: |engine - reference| over time (log axes)", height=240 * len(panels))
        f.update_xaxes(title_text="time t [s]", row=len(panels), col=1)
        figs.append(f)

    f = go.Figure()
    driven = False
    for name, tr in runs:
        inv = tr.meta.get("invariant", "jacobi")
        try:
            w = mx.work_corrected_invariant(tr)
            y = np.abs(w["corrected"])
            driven |= w["input_work_max_rel"] > 0
        except (ValueError, KeyError):
            x = tr[inv]
            y = np.abs(x - x[0]) / (abs(x[0]) or 1.0)
        t, yy = _thin(tr.t, y + 1e-17, n=1500, upper=True)
        f.add_trace(go.Scatter(x=t, y=yy, name=name, mode="lines", line=line(name)))
    what = ("|I(t) - I(0) - W(t)| / |I(0)|: the invariant's error after the work W of inputs and friction"
            if driven else "|I(t) - I(0)| / |I(0)|: drift of the conserved invariant")
    f.update_yaxes(type="log", exponentformat="power")
    f.update_layout(title=f"{sc}: {what}<br><sup>I = {mx.invariant_names(ref).get(ref.meta.get('invariant', 'jacobi'))}</sup>",
                    xaxis_title="time t [s]", yaxis_title=what.split(":")[0], height=460)
    figs.append(f)
    return "\n".join(fg.to_html(full_html=False, include_plotlyjs=False, config={"displaylogo": False}) for fg in figs)


def _render(blocks, out: Path) -> str:
    parts = []
    for b in blocks:
        kind = b[0]
        if kind == "h":
            parts.append(f"<h{b[1]} id=\"{_h.escape(re.sub(r'[^a-z0-9]+', '-', b[2].lower()))}\">{_inline(b[2])}</h{b[1]}>")
        elif kind == "p":
            if b[1]:
                parts.append(f"<p>{_inline(b[1])}</p>")
        elif kind == "md":
            parts.append(_md(b[1]))
        elif kind == "table":
            vc = {i for i, h in enumerate(b[1]) if h in ("verdict", "accurate", "unchanged")} or None
            parts.append(_table(b[1], b[2], vc))
        elif kind == "img":
            p = out / b[1]
            parts.append(_img(p, b[2]) if p.is_file() else f"<p>missing figure {_h.escape(b[1])}</p>")
        elif kind == "plot" and b[1] == "compare":
            parts.append('<div class="plots">' + _compare_plots(b[2]) + "</div>")
        elif kind == "pre":
            parts.append("<pre>" + _h.escape(b[1]) + "</pre>")
    return "\n".join(parts)


def render_html(blocks, appendix, out_dir) -> str:
    from plotly.offline import get_plotlyjs

    out = Path(out_dir)
    body = _render(blocks, out)
    app = _render(appendix, out)
    return ("<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\">"
            "<title>gyrowheel validation report</title>"
            f"<style>{_CSS}</style>"
            f"<script type=\"text/javascript\">{get_plotlyjs()}</script></head><body>\n"
            f"{body}\n<details><summary>Appendix: provenance and the derivation</summary>\n{app}\n</details>\n"
            "</body></html>\n")
