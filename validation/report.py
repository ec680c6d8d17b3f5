"""Run every validation case and write ``validation/REPORT.md`` (``make validate``).

Usage (from the repository root)::

    python -m validation.report [--scale full|small] [--only eos,haff]
                                [--resume] [--strict] [--out validation/REPORT.md]

Each case prints its ``case: measured ± err vs expected (deviation)`` lines and
its result is cached as JSON under ``out/validation/`` (``--resume`` re-uses a
cached case of the same scale whose engine source (``granular/*.py``) and case
module are unchanged, byte for byte, instead of re-running it, so an
interrupted report resumes case by case).  The report has a summary table, the
full table of checks (case, measured ± err, expected, deviation, tolerance,
verdict) and one section per case with its method, references and figure.
Exit status: 0 when the report was written (failures are findings, listed in
it), 1 with ``--strict`` if any check failed, 2 on a usage error.
"""

from __future__ import annotations

import argparse
import datetime as _dt
import hashlib
import importlib
import json
import os
import platform
import subprocess
import sys
import time
from pathlib import Path

from compare.fileio import atomic_write_text
from validation.outcome import CaseResult, Check

__all__ = ["CASES", "main", "write_report"]

#: Case modules in report order.
CASES = ("bouncing", "eos", "haff", "rough_cooling", "settled")
ROOT = Path(__file__).resolve().parent.parent
CACHE = ROOT / "out" / "validation"


def _git(*args) -> str:
    try:
        return subprocess.run(["git", *args], cwd=ROOT, capture_output=True, text=True,
                              timeout=20).stdout.strip()
    except (OSError, subprocess.SubprocessError):
        return ""


def engine_revision() -> str:
    """HEAD commit and whether the engine files differ from it."""
    head = _git("rev-parse", "--short", "HEAD") or "unknown"
    dirty = _git("status", "--porcelain", "--", "granular/")
    return head + (" (granular/ modified)" if dirty else "")


def code_fingerprint(case: str) -> str:
    """Hash of the engine's source (``granular/*.py``) and of the case module: a
    cached case result is re-used only while both are byte for byte the same,
    whatever the git state (a commit elsewhere in the repository keeps it)."""
    h = hashlib.sha256()
    for f in [*sorted((ROOT / "granular").glob("*.py")), ROOT / "validation" / f"{case}.py"]:
        h.update(f.name.encode() + b"\0" + f.read_bytes())
    return h.hexdigest()[:16]


def _from_dict(d: dict) -> CaseResult:
    checks = [Check(**{k: v for k, v in c.items()}) for c in d["checks"]]
    return CaseResult(d["name"], d["title"], checks, d["figures"], d["seconds"], d["summary"],
                      d.get("data", {}))


def _md_table(header, rows) -> str:
    out = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    for r in rows:
        out.append("| " + " | ".join(str(x).replace("|", "\\|") for x in r) + " |")
    return "\n".join(out)


def write_report(results: list, path: Path, scale: str, seconds: float, command: str) -> str:
    """Write the Markdown report for ``results`` to ``path``; returns the text."""
    n_fail = sum(len(r.failures) for r in results)
    lines = [
        "# Validation report: the event-driven engine against known physics",
        "",
        f"Generated {_dt.datetime.now(_dt.timezone.utc).strftime('%Y-%m-%d %H:%M UTC')} by "
        f"`{command}` (scale `{scale}`), engine revision {engine_revision()}, "
        f"{platform.machine()} with {os.cpu_count()} cores, Python "
        f"{platform.python_version()}. Total wall time {seconds / 60:.1f} min.",
        "",
        "Every row compares one measured quantity with its expected value under a "
        "tolerance fixed in `validation/config.py` before the runs. `info` rows are "
        "reported, not judged. A FAIL is a finding: the case sections explain each one.",
        "",
        "## Summary",
        "",
    ]
    rows = []
    for r in results:
        ps = sum(c.passed is True for c in r.checks)
        fs = sum(c.passed is False for c in r.checks)
        inf = sum(c.passed is None for c in r.checks)
        rows.append([f"[{r.title}](#{r.name})", ps, fs, inf, f"{r.seconds:.0f} s"])
    lines.append(_md_table(["case", "pass", "fail", "info", "wall time"], rows))
    lines += ["", f"**{n_fail} failing check(s).**" if n_fail else "**All checks pass.**", ""]
    lines += ["## All checks", ""]
    lines.append(_md_table(["case", "quantity", "measured ± err", "expected", "deviation",
                            "tolerance", "verdict"],
                           [c.row() for r in results for c in r.checks]))
    for r in results:
        lines += ["", f"<a id=\"{r.name}\"></a>", f"## {r.title}", "", r.summary, ""]
        for f in r.figures:
            rel = os.path.relpath(f, path.parent)
            lines += [f"![{r.name}]({rel})", ""]
        notes = [c for c in r.checks if c.note]
        if notes:
            lines += ["Notes:", ""]
            lines += [f"- **{c.case}**, {c.quantity} ({c.verdict}): {c.note}" for c in notes]
            lines.append("")
    text = "\n".join(lines) + "\n"
    atomic_write_text(path, text)
    return text


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(prog="python -m validation.report",
                                     description="Run the validation suite and write REPORT.md.")
    parser.add_argument("--scale", choices=("full", "small"), default="full")
    parser.add_argument("--only", default="", help="comma-separated subset of " + ",".join(CASES))
    parser.add_argument("--resume", action="store_true",
                        help="re-use cached case results (same scale, same engine and case source)")
    parser.add_argument("--strict", action="store_true", help="exit 1 if any check fails")
    parser.add_argument("--out", default=str(ROOT / "validation" / "REPORT.md"))
    parser.add_argument("--figures", default=None, help="figure directory")
    parser.add_argument("--cache", default=str(CACHE),
                        help="directory of the per-case JSON results (default out/validation)")
    parser.add_argument("--no-progress", action="store_true")
    try:
        args = parser.parse_args(argv)
    except SystemExit as exc:
        return int(exc.code or 0)
    names = [x.strip() for x in args.only.split(",") if x.strip()] or list(CASES)
    bad = [x for x in names if x not in CASES]
    if bad:
        print(f"error: unknown case {bad[0]!r}; expected one of {', '.join(CASES)}.",
              file=sys.stderr)
        return 2
    rev = engine_revision()
    t0 = time.perf_counter()
    results = []
    for name in names:
        cache = Path(args.cache) / f"{name}.{args.scale}.json"
        if args.resume and cache.exists():
            d = json.loads(cache.read_text())
            if d.get("code_fingerprint") == code_fingerprint(name) and all(
                    Path(f).exists() for f in d["figures"]):
                print(f"[{name}] cached result re-used ({cache})", flush=True)
                results.append(_from_dict(d))
                continue
        print(f"[{name}] running ...", flush=True)
        mod = importlib.import_module(f"validation.{name}")
        res = mod.run(scale=args.scale, figure_dir=args.figures, progress=not args.no_progress)
        res.print()
        d = res.as_dict()
        d["engine_revision"] = rev
        d["code_fingerprint"] = code_fingerprint(name)
        atomic_write_text(cache, json.dumps(d, default=float))
        results.append(res)
    seconds = time.perf_counter() - t0
    cmd = "python -m validation.report" + (f" --scale {args.scale}" if args.scale != "full"
                                           else "")
    out = Path(args.out)
    write_report(results, out, args.scale, seconds, cmd)
    n_fail = sum(len(r.failures) for r in results)
    print(f"wrote {out}: {n_fail} failing check(s), {seconds / 60:.1f} min", flush=True)
    return 1 if (args.strict and n_fail) else 0


if __name__ == "__main__":
    sys.exit(main())
