"""Regenerate every validation plot, report.md and a self-contained report.html from stored
results alone (docs/report.md).

Reads, under RESULTS_DIR (searched recursively): ``compare.json`` with its ``trajectories/``
(from ``gyrowheel compare``) and ``bench.csv`` (from ``gyrowheel bench``). Never simulates.
The report opens with the verdict (every engine and scenario against the tolerance suite,
harness/verdict.py), then the robot's comparison before the disk's, the bench per horizon, and
an appendix with the raw provenance and the derivation.
"""

from __future__ import annotations

import json
import math
import re
import sys
from importlib import resources
from pathlib import Path

from .. import models
from ..output import OutputDir, clean_text, mkdirs, safe_stem
from ..trajectory import Trajectory, write_atomic
from . import bench as bn
from . import verdict as vd
from .closed_loop import report_blocks as closed_loop_blocks
from .compare import load_doc, markdown_table
from .figures import model_figures
from .plots import fit_order, overlay_plots, work_precision_plots

__all__ = ["write_report", "find_results", "build_report", "render_markdown"]


def find_results(results_dir) -> tuple[list[Path], list[Path], list[Path]]:
    """compare.json files, bench.csv files, and trajectory CSVs that belong to no comparison."""
    root = Path(results_dir)
    if not root.is_dir():
        raise ValueError(f"results directory {str(root)!r}: not found")
    compares = sorted(p for p in root.rglob("compare.json"))
    benches = sorted(p for p in root.rglob("bench.csv"))
    owned = {c.parent / "trajectories" for c in compares}
    singles = []
    for p in sorted(root.rglob("*.csv")):
        if p.parent in owned or p.name == "bench.csv":
            continue
        try:
            with open(p) as fh:
                if fh.readline().startswith("# gyrowheel-trajectory "):
                    singles.append(p)
        except (OSError, UnicodeDecodeError):
            continue
    return compares, benches, singles


def _rel(p: Path, base: Path) -> str:
    try:
        return str(p.relative_to(base))
    except ValueError:
        return str(p)


def _order(doc: dict) -> tuple:
    """The robot before the disk, then by name (paper_robot, its variants, then the rest)."""
    name = doc["scenario"]["name"]
    return (0 if "robot" in name else 1, 0 if name.startswith("paper") else 1, name)


def _fmt(v) -> str:
    if isinstance(v, bool) or v is None:
        return str(v)
    if isinstance(v, float):
        return f"{v:.3g}" if math.isfinite(v) else str(v)
    return str(v)


def _provenance_rows(prov: dict) -> list[list[str]]:
    m = prov.get("machine", {})
    g = prov.get("git", {})
    commit = g.get("commit") or "not a git checkout"
    if g.get("dirty"):
        commit += " (with uncommitted changes)"
    rows = [["machine", f"{m.get('cpu', '?')}, {m.get('cpus', '?')} CPUs, {m.get('platform', '?')}"],
            ["Python", str(m.get("python", "?"))], ["gyrowheel commit", commit],
            ["created", str(prov.get("created_utc", "?"))]]
    rows += [[k, str(x)] for k, x in sorted(prov.get("versions", {}).items()) if x]
    return rows


# -- the report as blocks, rendered to Markdown (here) and HTML (report_html.py) --------------
# ("h", level, text) ("p", text) ("table", head, rows) ("img", path, alt) ("plot", kind, payload)
# ("pre", text) ("md", text)


def _inside(base: Path, rel, doc_path: Path) -> Path:
    """A file named by a stored result: it must lie inside the result's folder (a crafted
    ``../..`` or absolute path is refused, naming the file that gave it)."""
    if not isinstance(rel, str) or not rel:
        raise ValueError(f"{doc_path}: a trajectory entry is not a file name: {rel!r}")
    p = (base / rel).resolve()
    try:
        p.relative_to(base.resolve())
    except ValueError:
        raise ValueError(f"{doc_path}: trajectory {rel!r} lies outside its folder {str(base)!r}") from None
    return p


def _suite_name(f: Path) -> str:
    """A suite file as ``models/<model>/cases/<file>`` (where it lives in the package)."""
    parts = Path(f).parts
    return "/".join(parts[parts.index("models"):]) if "models" in parts else Path(f).name


def _verdict_blocks(docs, targets: dict | None = None) -> tuple[list, list]:
    files = vd.suite_files()
    cases = vd.load_suite(files) if files else []
    verdicts = []
    for doc in docs:  # the comparison's own targets (compare --target), then the report's
        verdicts += vd.judge(doc, cases, {**doc.get("targets", {}), **(targets or {})})
    bl = [("h", 2, "Verdict")]
    if not files:
        bl.append(("p", "The tolerance suite (gyrowheel/models/<model>/cases/cross_validation*.toml) was not "
                        "found in this installation: no run is judged unchanged."))
    n = vd.summary_counts(verdicts)
    a, u = n["accurate"], n["unchanged"]
    selfc = a.get("self-check", 0)
    bl.append(("p", f"**Accurate** (every error at most the model's accuracy target): {a.get('yes', 0)} yes, "
                    f"{a.get('no', 0)} no, {a.get('no target', 0)} without a target, {a.get('not run', 0)} not run. "
                    f"**Unchanged** (every metric within the tolerance of its recorded measurement): "
                    f"{u.get('yes', 0)} yes, {u.get('no', 0)} no, {u.get('no case', 0)} without a case, "
                    f"{u.get('not run', 0)} not run. Of {len(verdicts) - selfc} engine runs"
                    + (f", besides {selfc} self-check(s) of the reference against itself" if selfc else "") + "."))
    bl.append(("p", "The two answer different questions. *Accurate* compares the error with a physically "
                    "motivated target (the model's targets.toml: what the real system's sensors would resolve, "
                    "e.g. lean 0.05 deg, heading 0.2 deg, path 1 mm, slip 1 mm/s over 3 s for the robot; "
                    "`--target KEY=VALUE` overrides one). *Unchanged* compares it with the suite's tolerance, "
                    "a few times the recorded measurement (" + (", ".join(f"`{_suite_name(f)}`" for f in files)
                                                                  or "no suite") + "): it says that nothing "
                    "moved since the measurement, not that the engine is accurate."))
    rows = []
    for v in verdicts:
        acc = "; ".join(f"{k} {_fmt(m)} <= {_fmt(t)} {'ok' if ok else 'MISSES'}" if ok is not None
                        else f"{k} not measured" for k, m, t, ok in v.accuracy)
        checks = "; ".join(f"{k} {_fmt(m)} <= {_fmt(t)} {'ok' if ok else 'FAILS'}" if k != "stop"
                           else f"stop {m} (expected {t}) {'ok' if ok else 'FAILS'}" for k, m, t, ok in v.checks)
        rows.append([v.engine, v.scenario, _word(v.accurate), acc or v.target_source or "-",
                     _word(v.unchanged), checks or v.note, v.source])
    bl.append(("table", ["engine", "scenario", "accurate", "error <= target", "unchanged",
                         "measured <= tolerance", "where its error comes from"], rows))
    return bl, verdicts


def _word(outcome: str) -> str:
    return outcome.upper() if outcome in ("yes", "no") else outcome


def _settings_blocks(doc) -> list:
    rows = []
    for e in doc["engines"]:
        for k, v in sorted(e.get("settings", {}).items()):
            rows.append([e["engine"], k, _fmt(v)])
    vrows = [[e["engine"], k, str(x)] for e in doc["engines"] for k, x in sorted(e.get("versions", {}).items())]
    bl = [("h", 3, "Settings"), ("table", ["engine", "setting", "value"], rows)]
    if vrows:
        bl += [("h", 3, "Versions"), ("table", ["engine", "package", "version"], vrows)]
    return bl


def _results(results_dir):
    """find_results, or ValueError when the folder holds nothing to report (checked before the
    output folder is made: a refused report leaves no --out behind)."""
    if not Path(results_dir).is_dir():
        raise ValueError(f"results directory {str(results_dir)!r}: not a folder")
    compares, benches, singles = find_results(results_dir)
    if not (compares or benches or singles or _stored_docs(Path(results_dir), "sweep")
            or _stored_docs(Path(results_dir), "modes")):
        raise ValueError(f"results directory {str(results_dir)!r}: no compare.json, bench.csv, sweep, modes result "
                         "or trajectory under it")
    return compares, benches, singles


def build_report(results_dir, out_dir, targets: dict | None = None, progress=None) -> tuple[list, list, list]:
    """(blocks, appendix blocks, verdicts): the whole report, plots written under out_dir/figures;
    ``targets``: the user's accuracy targets over the models' (metric -> value); ``progress``:
    called with one line per step (each comparison's figures take seconds)."""
    say = progress or (lambda _line: None)
    compares, benches, singles = _results(results_dir)
    out = Path(out_dir)
    figs = out / "figures"
    mkdirs(figs)
    loaded = sorted(((load_doc(cj), cj) for cj in compares), key=lambda x: _order(x[0]))
    blocks = [("h", 1, "gyrowheel validation report"),
              ("p", "Every engine against the analytic Kane reference (rtol = atol = 1e-12) on the Gyrover-type "
                    "one-wheel robot. Generated by `gyrowheel report` from stored results, without simulating.")]
    vb, verdicts = _verdict_blocks([d for d, _ in loaded], targets)
    blocks += vb
    appendix = [("h", 2, "Appendix A: provenance")]
    used = set()
    for i, (doc, cj) in enumerate(loaded):
        say(f"report: [{i + 1}/{len(loaded)}] {doc['scenario']['name']} ({_rel(cj.parent, Path(results_dir))}): "
            f"tables and figures of {len(doc['engines'])} engine(s)")
        base = cj.parent
        sc = doc["scenario"]
        tag = safe_stem(sc["name"])  # a folder name from data: a safe stem, never a path
        while tag in used:
            tag += "_"
        used.add(tag)
        fdir = figs / tag
        blocks += [("h", 2, f"{sc['name']}: engines against the reference over {sc['duration']:g} s"),
                   ("p", sc.get("description", "")), ("p", f"Results: `{_rel(base, Path(results_dir))}`"),
                   ("md", markdown_table(doc))]
        ref = Trajectory.read_csv(_inside(base, doc["reference"]["trajectory"], cj))
        trajs = {e["engine"]: Trajectory.read_csv(_inside(base, e["trajectory"], cj))
                 for e in doc["engines"] if e.get("trajectory")}
        blocks.append(("plot", "compare", {"ref": ref, "trajs": trajs, "scenario": sc["name"]}))
        for p in overlay_plots(ref, trajs, fdir, sc["name"]):
            blocks.append(("img", _rel(p, out), p.stem))
        blocks += closed_loop_blocks(ref, trajs, fdir, out)  # [] for an open-loop scenario
        links = []
        for name, tr in [("reference", ref)] + list(trajs.items()):
            if name == "reference":
                pf = model_figures(tr, fdir / "model_figures", prefix="reference_", label="reference (Kane, rtol 1e-12)")
            else:
                pf = model_figures(tr, fdir / "model_figures", prefix=f"{safe_stem(name)}_", reference=ref)
            links.append([name] + [f"[{p.stem.split('_', 1)[1]}]({_rel(p, out)})" for p in pf])
        blocks += [("h", 3, "The paper's figures, each engine on the reference"),
                   ("table", ["run", "coordinates", "contact path", "rates"], links)]
        blocks += _settings_blocks(doc)
        appendix += [("h", 3, f"{sc['name']} ({_rel(base, Path(results_dir))})"),
                     ("table", ["item", "value"], _provenance_rows(doc.get("provenance", {}))),
                     ("p", "command: `" + " ".join(doc.get("command") or ["?"]) + "`")]

    for bc in benches:
        say(f"report: bench {_rel(bc, Path(results_dir))}")
        rec_all = bn.wide(bn.load_rows(bc))
        parts = bn.split_by_horizon(rec_all)
        blocks += [("h", 2, "Work-precision benchmark"),
                   ("p", f"Results: `{_rel(bc, Path(results_dir))}` ({len(rec_all)} configurations"
                         + (f", over {len(parts)} horizons, shown apart" if len(parts) > 1 else "") + ")")]
        for h, rec in parts.items():
            blocks += [("h", 3, f"Horizon {h:g} s: cheapest setting reaching a lean error"),
                       ("md", bn.summary_markdown(rec))]
            for p in work_precision_plots(rec, figs / "bench" / (f"{h:g}s" if len(parts) > 1 else "")):
                blocks.append(("img", _rel(p, out), p.stem))
            groups = {}
            for r in rec:
                groups.setdefault((r["scenario"], r["engine"], r["variant"], r["knob"]), []).append(r)
            rows = []
            for (sc, e, v, k), rs in sorted(groups.items()):
                pts = [(r["knob_value"], r.get("err_lean_max", float("nan"))) for r in rs if not r.get("note")]
                slope = fit_order([p[0] for p in pts], [p[1] for p in pts]) if pts else float("nan")
                rows.append([sc, e, v, k, f"{slope:.2f}", str(len(pts))])
            blocks += [("p", f"Fitted convergence orders over {h:g} s (slope of log lean error against log step or "
                             "rtol, over the three finest settings with errors above the reference's 1e-10 rad "
                             "floor; a slope far below the method's order marks an accuracy floor)"),
                       ("table", ["scenario", "engine", "variant", "knob", "fitted slope", "points"], rows)]
        last = _last_provenance(bc.with_name("bench_provenance.jsonl"))
        if last is not None:
            appendix += [("h", 3, f"bench ({_rel(bc, Path(results_dir))}), latest run"),
                         ("table", ["item", "value"], _provenance_rows(last))]

    say("report: modes and atlas results")
    blocks += _atlas_blocks(Path(results_dir), figs, out)

    if singles:
        blocks += [("h", 2, "Stored trajectories: each model's figures")]
        rows = []
        for p in singles:
            tr = Trajectory.read_csv(p)
            pf = model_figures(tr, figs / "trajectories", prefix=f"{p.stem}_")
            rows.append([f"`{_rel(p, Path(results_dir))}`", tr.meta.get("engine", "?"),
                         tr.meta.get("scenario", {}).get("name", "?"), f"{tr.stop.reason} at {tr.stop.t:g} s",
                         ", ".join(f"[fig{q.stem.split('_fig', 1)[1]}]({_rel(q, out)})" for q in pf)])
        blocks.append(("table", ["file", "engine", "scenario", "stop", "figures"], rows))

    # the derivation of each model the results are about (the default model's when none says)
    present = {(d.get("scenario") or {}).get("model") or models.DEFAULT for d, _ in loaded} or {models.DEFAULT}
    docs = [(m, models.get(m)) for m in models.names() if m in present and models.get(m).derivation]
    for m, spec in docs:
        text = resources.files(spec.package).joinpath(spec.derivation).read_text()
        appendix += [("h", 2, "Appendix B: the derivation" + (f" ({m})" if len(docs) > 1 else "")),
                     ("md", "\n".join(line if not line.startswith("#") else "##" + line for line in text.splitlines()))]
    return blocks, appendix, verdicts


def _last_provenance(path: Path) -> dict | None:
    """The provenance of the last well-formed line of bench_provenance.jsonl (None: no file or
    no such line; a damaged line is skipped with a warning, as bench.csv's damaged rows are)."""
    if not path.is_file():
        return None
    last = None
    try:
        lines = path.read_text(encoding="utf-8").splitlines()
    except (OSError, UnicodeDecodeError) as e:
        raise ValueError(f"{path}: cannot be read ({e})") from None
    for n, line in enumerate(lines, 1):
        if not line.strip():
            continue
        try:
            rec = json.loads(line)
        except ValueError:
            rec = None
        if not (isinstance(rec, dict) and isinstance(rec.get("provenance", {}), dict)):
            print(f"gyrowheel: warning: {path}: line {n} is not a provenance record; skipped", file=sys.stderr)
            continue
        last = rec.get("provenance", {})
    return last


def _stored_docs(root: Path, kind: str):
    """(json path, doc) of every stored sweep (``kind="sweep"``: a doc with a ``grid``) or modes
    result (``kind="modes"``: a doc with ``boundaries``) under root."""
    out = []
    for p in sorted(root.rglob("*.json")):
        try:
            doc = json.loads(p.read_text())
        except (OSError, ValueError, UnicodeDecodeError):
            continue
        if isinstance(doc, dict) and ((kind == "sweep" and "grid" in doc and "csv" in doc)
                                      or (kind == "modes" and "boundaries" in doc and "sweep" in doc)):
            _check_stored(p, doc, kind)
            out.append((p, doc))
    return out


def _check_stored(p: Path, doc: dict, kind: str) -> None:
    """A stored sweep or modes document has the fields the atlas reads (ValueError naming the
    file and the field): a crafted or damaged one is refused, not half-drawn."""
    def need(ok, msg):
        if not ok:
            raise ValueError(f"{p}: {msg}")

    num = lambda v: isinstance(v, (int, float)) and not isinstance(v, bool)  # noqa: E731
    need(isinstance(doc.get("scenario", {}), dict), "'scenario' must be an object")
    if kind == "sweep":
        need(isinstance(doc["csv"], str) and doc["csv"], "'csv' must be a file name")
        need(isinstance(doc["grid"], list), "'grid' must be a list")
        for i, g in enumerate(doc["grid"]):
            need(isinstance(g, str) or (isinstance(g, dict) and isinstance(g.get("key"), str)
                                        and isinstance(g.get("values"), list)),
                 f"grid[{i}] must be an axis {{key, values}}")
        return
    sw, bnd = doc["sweep"], doc["boundaries"]
    need(isinstance(sw, dict) and isinstance(sw.get("key"), str), "sweep.key must be a string")
    need(isinstance(sw.get("values", []), list), "sweep.values must be a list")
    need(isinstance(doc.get("about", ""), str), "'about' must be a string")
    need(isinstance(bnd, dict), f"'boundaries' must be an object, got {type(bnd).__name__}")
    ref = bnd.get("reference", [])
    need(isinstance(ref, list) and all(isinstance(b, dict) and num(b.get("value")) for b in ref),
         "boundaries.reference must be a list of {value: number, ...}")


def _atlas_blocks(root: Path, figs: Path, out: Path) -> list:
    """The operating-space atlas from stored results: each modes result's eigenvalue plot and
    stability boundaries (docs/modes.md), each sweep's error heatmaps (docs/atlas.md)."""
    from .sweep_plots import heatmaps

    blocks = []
    modes = _stored_docs(root, "modes")
    if modes:
        blocks += [("h", 2, "Modes: eigenvalues against the swept variable, stability boundaries"),
                   ("p", "The reference linearised exactly about the steady motion (lines), each engine's modes "
                         "fitted from small-perturbation runs (markers); docs/modes.md.")]
    for p, doc in modes:
        key = doc["sweep"]["key"]
        bnd = doc["boundaries"].get("reference", [])
        rows = [[f"{b['value']:.10g}", str(b.get("unstable_side", ""))] for b in bnd]
        blocks += [("h", 3, f"{doc.get('scenario', {}).get('name', p.stem)} about {doc['about']}, over {key}"),
                   ("p", f"Results: `{_rel(p, root)}`")]
        if rows:
            blocks.append(("table", [f"reference stability boundary ({key})", "unstable side"], rows))
        png = p.with_suffix(".png") if p.name != "modes.json" else p.with_name("modes.png")
        if png.is_file():
            blocks.append(("img", _rel(png, out), png.stem))
    sweeps = _stored_docs(root, "sweep")
    if sweeps:
        blocks += [("h", 2, "Atlas: error maps over the operating range"),
                   ("p", "Each engine's errors over the grid beside the reference's own amplification of a "
                         "perturbation of the size of the engine's initial-state mapping error (the "
                         "conditioning); docs/atlas.md.")]
    for p, doc in sweeps:
        csv_path = p.with_name(Path(doc["csv"]).name)
        if not csv_path.is_file():
            continue
        grid = " x ".join(f"{g['key']} ({len(g['values'])})" if isinstance(g, dict) else str(g) for g in doc["grid"])
        blocks += [("h", 3, f"{p.stem}: {grid}"),
                   ("p", f"Results: `{_rel(csv_path, root)}`")]
        for png in heatmaps(csv_path, figs / "atlas", prefix=p.stem):
            blocks.append(("img", _rel(png, out), png.stem))
    return blocks


def _md_table(head, rows) -> str:
    esc = lambda x: str(x).replace("|", "\\|").replace("\n", " ")  # noqa: E731
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    lines += ["| " + " | ".join(esc(x) for x in r) + " |" for r in rows]
    return "\n".join(lines)


def safe_md(text) -> str:
    """Text for report.md: no raw HTML (a ``<`` that could open a tag is escaped), links only
    http(s), anchors and relative paths (others become text), no control characters but newlines."""
    from .report_html import safe_url

    s = "\n".join(clean_text(line) for line in str(text).split("\n"))
    s = re.sub(r"<(?=[A-Za-z/!?])", "&lt;", s)

    def link(m):
        return m.group(0) if safe_url(m.group(2)) else f"{m.group(1)} (`{m.group(2)}`)"

    return re.sub(r"\[([^\]]+)\]\(([^)]+)\)", link, s)


def render_markdown(blocks) -> str:
    md = []
    for b in blocks:
        if b[0] == "h":
            md += ["#" * b[1] + " " + safe_md(b[2]), ""]
        elif b[0] in ("p", "md"):
            if b[1]:
                md += [safe_md(b[1]), ""]
        elif b[0] == "table":
            md += [safe_md(_md_table(b[1], b[2])), ""]
        elif b[0] == "img":
            md += [f"![{b[2]}]({b[1]})", ""]
        elif b[0] == "pre":
            md += ["```", "\n".join(clean_text(line) for line in str(b[1]).split("\n")).replace("```", "` ` `"),
                   "```", ""]
    return "\n".join(md) + "\n"


def write_report(results_dir, out_dir, parents: bool = True, targets: dict | None = None, progress=None) -> Path:
    """report.md and report.html (self-contained) under out_dir; returns report.md's path;
    ``targets``: the user's accuracy targets (metric -> value) over the models'."""
    from .report_html import render_html

    _results(results_dir)  # refused before --out is made
    with OutputDir(out_dir, parents=parents) as od:
        out = od.root
        od.forget("report.md")
        blocks, appendix, verdicts = build_report(results_dir, out, targets, progress)
        md = render_markdown(blocks + appendix)
        html = render_html(blocks, appendix, out)
        od.remove_stale("figures")
        write_atomic(out / "report.html", html)
        return write_atomic(out / "report.md", md)
