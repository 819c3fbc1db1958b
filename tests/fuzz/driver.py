"""Fuzz driver: run `puckapp analyze` on damaged captures, each in a fresh process, and classify them.

    python tests/fuzz/driver.py --cases 2000 --seed 1 --jobs 2 --out results.json

Each case is written to a file and analysed by `puckapp.cli.main.main(["analyze", FILE, ...])` in a
child forked from this process (puckapp already imported, so a case costs milliseconds, and the
child is exactly a CLI run: its exit code, stdout and stderr). A child killed by a signal is a
crash; one still running after --hang-s seconds is killed and counted as a hang; a traceback, an
"unexpected" error or an exit code other than 0 or 2 is a failure; an error must be one line
"puckapp: error: <file>: ..." on stderr and exit 2, a success one JSON object on stdout and nothing
on stderr (anything else is "noisy"). Peak memory comes from wait4. The driver is single-threaded
and never reads a C3D itself, so forking it is safe.
"""

from __future__ import annotations

import argparse
import json
import os
import random
import select
import signal
import sys
import tempfile
import time
from pathlib import Path

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
os.environ.setdefault("OMP_NUM_THREADS", "1")
HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))
sys.path.insert(0, str(HERE.parents[1]))

import mutators  # noqa: E402
import mutators22  # noqa: E402

FORMATS = ("c3d", "vicon-csv", "qtm-tsv")
# Issue 22: C3D rebuilt after structure-aware mutations, text numbers Python accepts, marker-set
# files and option values (both against a good capture).
EXTRA_FORMATS = ("c3d-structure", "text-numbers", "markerset", "options")
EXT = {"c3d": "c3d", "vicon-csv": "csv", "qtm-tsv": "tsv", "c3d-structure": "c3d", "text-numbers": "csv",
       "markerset": "json", "options": "csv"}
CLASSES = ("clean_error", "success", "crash", "hang", "traceback", "noisy", "memory", "invalid_json")


def _child(path: str, out: str, err: str, argv: list[str] | None = None) -> None:
    """In the forked child: run the CLI on one file with stdout/stderr going to files."""
    try:
        for fd, name in ((1, out), (2, err)):
            f = os.open(name, os.O_WRONLY | os.O_CREAT | os.O_TRUNC, 0o600)
            os.dup2(f, fd)
            os.close(f)
        sys.stdout = os.fdopen(1, "w", closefd=False)
        sys.stderr = os.fdopen(2, "w", closefd=False)
        from puckapp.cli.main import main

        rc = main(argv or ["analyze", path, "--target-offset", mutators.TARGET_OFFSET, "--json"])
        sys.stdout.flush()
        sys.stderr.flush()
        os._exit(int(rc))
    except BaseException:  # noqa: BLE001 - a Python-level escape is a finding, report it as such
        import traceback

        try:
            traceback.print_exc()
            sys.stderr.flush()
        finally:
            os._exit(99)


def classify(path: str, rc: int | None, signaled: int | None, hung: bool, out: str, err: str,
             rss_mb: float, memory_limit_mb: float) -> str:
    if hung:
        return "hang"
    if signaled:
        return "crash"
    if "Traceback" in err or "unexpected" in err or rc not in (0, 2):
        return "traceback"
    if rss_mb > memory_limit_mb:
        return "memory"
    err_lines = err.splitlines()
    if rc == 2:
        ok = len(err_lines) == 1 and err_lines[0].startswith("puckapp: error: ") and path in err_lines[0]
        return "clean_error" if ok else "noisy"
    out_lines = [ln for ln in out.splitlines() if ln.strip()]
    if err_lines or len(out_lines) != 1:
        return "noisy"
    try:
        json.loads(out_lines[0], parse_constant=_not_json)  # NaN / Infinity are not JSON
    except ValueError:
        return "invalid_json"
    return "success"


def _not_json(text: str):
    raise ValueError(f"{text} is not JSON")


def run_cases(cases: list[tuple[str, str, str]], work: Path, *, jobs: int, hang_s: float,
              memory_limit_mb: float, progress: bool = False) -> list[dict]:
    """Run (fmt, description, path) cases, `jobs` at a time; one result dict per case, in order."""
    results: list[dict | None] = [None] * len(cases)
    running: dict[int, tuple[int, int, float, str, str]] = {}  # pidfd -> (index, pid, start, out, err)
    next_case = 0
    done = 0
    while next_case < len(cases) or running:
        while next_case < len(cases) and len(running) < jobs:
            fmt, desc, path, *rest = cases[next_case]
            out, err = str(work / f"{next_case}.out"), str(work / f"{next_case}.err")
            pid = os.fork()
            if pid == 0:
                _child(path, out, err, rest[0] if rest else None)
            running[os.pidfd_open(pid)] = (next_case, pid, time.monotonic(), out, err)
            next_case += 1
        now = time.monotonic()
        wait = max(0.0, min(start + hang_s - now for _, _, start, _, _ in running.values()))
        ready, _, _ = select.select(list(running), [], [], wait)
        now = time.monotonic()
        for pidfd in list(running):
            i, pid, start, out, err = running[pidfd]
            hung = pidfd not in ready and now - start >= hang_s
            if pidfd not in ready and not hung:
                continue
            if hung:
                os.kill(pid, signal.SIGKILL)
            _, status, usage = os.wait4(pid, 0)
            os.close(pidfd)
            del running[pidfd]
            seconds = time.monotonic() - start
            fmt, desc, path, *rest = cases[i]
            must_name = rest[1] if len(rest) > 1 else path
            out_text = Path(out).read_text(errors="replace")
            err_text = Path(err).read_text(errors="replace")
            rc = os.WEXITSTATUS(status) if os.WIFEXITED(status) else None
            sig = os.WTERMSIG(status) if os.WIFSIGNALED(status) and not hung else None
            rss_mb = usage.ru_maxrss / 1024.0
            cls = classify(must_name, rc, sig, hung, out_text, err_text, rss_mb, memory_limit_mb)
            first_err = err_text.strip().splitlines()[0][:300] if err_text.strip() else ""
            results[i] = {"fmt": fmt, "case": desc, "file": path, "class": cls, "rc": rc, "signal": sig,
                          "seconds": round(seconds, 3), "rss_mb": round(rss_mb, 1), "stderr": first_err,
                          "stderr_lines": len(err_text.splitlines()),
                          "stderr_tail": err_text.strip().splitlines()[-1][:300] if err_text.strip() else ""}
            os.unlink(out)
            os.unlink(err)
            done += 1
            if progress and done % 100 == 0:
                print(f"  {done}/{len(cases)} cases", file=sys.stderr, flush=True)
    return [r for r in results if r is not None]


def summarize(results: list[dict]) -> dict[str, dict]:
    table: dict[str, dict] = {}
    for r in results:
        row = table.setdefault(r["fmt"], {"cases": 0, **{c: 0 for c in CLASSES}, "max_s": 0.0, "max_rss_mb": 0.0,
                                          "reader_crashed": 0, "reader_timeout": 0})
        row["cases"] += 1
        row[r["class"]] += 1
        row["max_s"] = max(row["max_s"], r["seconds"])
        row["max_rss_mb"] = max(row["max_rss_mb"], r["rss_mb"])
        row["reader_crashed"] += "the reader crashed" in r["stderr"]
        row["reader_timeout"] += "could not read C3D (took over" in r["stderr"]
    return table


def markdown(table: dict[str, dict]) -> str:
    head = "| format | cases | clean error | success | crash (signal) | hang > 10 s | traceback / unexpected | noisy | " \
           "memory > limit | reader crashed (isolated) | reader timeout | slowest s | peak RSS MB |"
    lines = [head, "|" + "|".join("---" for _ in range(head.count("|") - 1)) + "|"]
    for fmt, r in table.items():
        lines.append(f"| {fmt} | {r['cases']} | {r['clean_error']} | {r['success']} | {r['crash']} | {r['hang']} | "
                     f"{r['traceback']} | {r['noisy']} | {r['memory']} | {r['reader_crashed']} | "
                     f"{r['reader_timeout']} | {r['max_s']:.2f} | {r['max_rss_mb']:.0f} |")
    return "\n".join(lines)


def _case(r: random.Random, bases, fmt: str, path: Path, good: Path) -> tuple:
    """One case: (format, description, file, argv or None, text the one error line must hold)."""
    analyze = ["analyze", str(good), "--target-offset", mutators.TARGET_OFFSET, "--json"]
    if fmt == "c3d-structure":
        base = r.choice(bases["c3d"])
        data = mutators22.c3d_structure(r, base.data)
        if r.random() < 0.2:  # and a file name that is not UTF-8
            path = path.with_name(path.stem + "-\udcff\udcfe.c3d")
        path.write_bytes(data)
        from puckapp.display import without_surrogates

        return fmt, f"{base.name}:structure", str(path), None, without_surrogates(str(path))
    if fmt == "text-numbers":
        base = r.choice(bases["vicon-csv"] + bases["qtm-tsv"])
        path = path.with_suffix(".csv" if base.fmt == "vicon-csv" else ".tsv")
        path.write_bytes(mutators22.text_numbers(r, base.data, base.fmt))
        return fmt, f"{base.name}:numbers", str(path), None, str(path)
    if fmt == "markerset":
        desc, data = mutators22.marker_set(r)
        path.write_bytes(data)
        return fmt, desc, str(path), [*analyze, "--marker-set", str(path)], "puckapp: error: "
    if fmt == "options":
        desc, extra = mutators22.options(r)
        return fmt, desc, str(good), [*analyze, *extra], "puckapp: error: "
    desc, data = mutators.make_case(r, bases, fmt)
    path.write_bytes(data)
    return fmt, desc, str(path), None, str(path)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--cases", type=int, default=20, help="cases per format")
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--formats", default=",".join(FORMATS),
                    help=f"comma-separated, of {', '.join(FORMATS + EXTRA_FORMATS)}")
    ap.add_argument("--jobs", type=int, default=1)
    ap.add_argument("--hang-s", type=float, default=10.0)
    ap.add_argument("--memory-limit-mb", type=float, default=1024.0)
    ap.add_argument("--out", type=Path, help="write all results as JSON here")
    ap.add_argument("--keep", type=Path, help="copy the files of failing cases here")
    ap.add_argument("--progress", action="store_true")
    args = ap.parse_args(argv)

    import puckapp.capture.analyze  # noqa: F401 - warm every import the children need
    import puckapp.cli.main  # noqa: F401
    import scipy.spatial  # noqa: F401

    with tempfile.TemporaryDirectory(prefix="puckapp-fuzz-") as tmp:
        tmp = Path(tmp)
        bases = mutators.build_bases(tmp / "bases")
        (tmp / "cases").mkdir()
        (tmp / "io").mkdir()
        cases = []
        good_csv = tmp / "bases" / "good.csv"
        good_csv.write_bytes(bases["vicon-csv"][0].data)
        for fmt in args.formats.split(","):
            for i in range(args.cases):
                r = random.Random(f"{args.seed}-{fmt}-{i}")
                cases.append(_case(r, bases, fmt, tmp / "cases" / f"{fmt}-{i:05d}.{EXT[fmt]}", good_csv))
        t0 = time.monotonic()
        results = run_cases(cases, tmp / "io", jobs=args.jobs, hang_s=args.hang_s,
                            memory_limit_mb=args.memory_limit_mb, progress=args.progress)
        wall = time.monotonic() - t0
        bad = [r for r in results if r["class"] not in ("clean_error", "success")]
        if args.keep and bad:
            args.keep.mkdir(parents=True, exist_ok=True)
            for r in bad:
                Path(args.keep, Path(r["file"]).name).write_bytes(Path(r["file"]).read_bytes())
    table = summarize(results)
    report = {"seed": args.seed, "cases_per_format": args.cases, "wall_s": round(wall, 1), "table": table,
              "failures": bad, "results": results}
    if args.out:
        args.out.write_text(json.dumps(report))
    print(markdown(table))
    for r in bad[:40]:
        print(f"{r['class']:12s} {r['fmt']:9s} {r['case']:40s} {r['seconds']:6.2f}s rc={r['rc']} {r['stderr'][:160]}")
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main())
