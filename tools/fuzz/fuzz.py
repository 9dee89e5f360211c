"""Fuzzing campaign: many inputs per target, in worker subprocesses under a memory cap.

    python tools/fuzz/fuzz.py [--targets grammar,expr,story,recording,events]
                              [--inputs N] [--batch B] [--seed S] [--mem-mb M]
                              [--time-limit T] [--out DIR] [--findings DIR]
    python tools/fuzz/fuzz.py --replay tools/fuzz/findings/FILE
    python tools/fuzz/fuzz.py --collect STATE... [--findings DIR]

Each target gets ``--inputs`` inputs, drawn by hypothesis in worker processes
(``worker.py``) of ``--batch`` inputs each, every worker under
``RLIMIT_AS`` = its size after imports + ``--mem-mb`` and every input under
``--time-limit`` CPU seconds (and 12 x as many wall-clock seconds, at least 60, for a
blocked read).  A worker that dies (a crash, the memory cap hit in C code) or stops
making progress (a hang the in-process timers could not interrupt: killed a minute
after its wall-clock limit) is reported with the input it was running and
replaced by a new one (next seed) for the inputs left.  The campaign prints one line
per target (inputs run, clean errors, findings, seconds, peak memory) and writes each
finding as a replayable file in ``--findings`` (default ``tools/fuzz/findings``):
``TARGET-KIND-N.EXT`` (the input: ``.hpts``, ``.yaml``, ``.json``) and ``.txt`` (the
signature and traceback).  Exit status 0 when nothing was found, 1 otherwise.

``--replay FILE`` runs one input file in-process and prints the outcome (a
traceback for an exception).
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
ROOT = HERE.parents[1]
ALL = ["grammar", "expr", "story", "recording", "events"]


def run_target(target: str, inputs: int, batch: int, seed: int, mem_mb: int,
               time_limit: float, state_root: Path) -> dict:
    done = 0
    totals = {"ok": 0, "clean": 0, "finding": 0, "crashes": 0, "workers": 0}
    findings: list[dict] = []
    peak = 0.0
    t0 = time.perf_counter()
    k = 0
    while done < inputs:
        n = min(batch, inputs - done)
        state = state_root / f"{target}-{k}"
        if state.exists():
            shutil.rmtree(state)
        cmd = [sys.executable, str(HERE / "worker.py"), target, "--count", str(n),
               "--seed", str(seed * 100_003 + k), "--state", str(state),
               "--mem-mb", str(mem_mb), "--time-limit", str(time_limit)]
        env = {**os.environ, "PYTHONPATH": str(ROOT), "OPENBLAS_NUM_THREADS": "1",
               "OMP_NUM_THREADS": "1", "MKL_NUM_THREADS": "1", "PYOPENGL_PLATFORM": "egl"}
        proc = subprocess.Popen(cmd, cwd=ROOT, env=env, stdout=subprocess.PIPE,
                                stderr=subprocess.STDOUT)
        totals["workers"] += 1
        hung = False
        last_change = time.monotonic()
        last_mtime = None
        while proc.poll() is None:
            time.sleep(0.2)
            cur = state / "current"
            try:
                mt = cur.stat().st_mtime_ns
            except OSError:
                mt = None
            if mt != last_mtime:
                last_mtime, last_change = mt, time.monotonic()
            elif time.monotonic() - last_change > max(60.0, 12 * time_limit) + 60 + (
                    120 if mt is None else 0):
                proc.kill()
                hung = True
        out = proc.stdout.read().decode("utf-8", "replace") if proc.stdout else ""
        proc.wait()
        if (state / "findings.jsonl").exists():
            for line in (state / "findings.jsonl").read_text(errors="surrogatepass").splitlines():
                findings.append(json.loads(line))
        result = state / "result.json"
        if result.exists():
            r = json.loads(result.read_text())
            for key in ("ok", "clean", "finding"):
                totals[key] += r[key]
            peak = max(peak, r["peak_rss_mb"])
            done += n
        else:  # the worker died or hung on the input in `current`
            totals["crashes"] += 1
            x, before = None, 0
            if (state / "current").exists():
                try:
                    head, _, body = (state / "current").read_text(
                        errors="surrogatepass").partition("\n")
                    before, x = int(head), json.loads(body)
                except ValueError:
                    x = None
            kind = "hang" if hung else "crash"
            findings.append({"target": target, "kind": kind,
                             "signature": f"{kind} of the worker (exit {proc.returncode})",
                             "detail": out[-3000:], "input": x, "count": 1})
            # its findings so far are in findings.jsonl; count the inputs it got through
            totals["ok"] += before  # approximate split: the worker's counts died with it
            done += before + 1
            if totals["crashes"] > 20:
                print(f"{target}: too many crashes, stopping", file=sys.stderr)
                break
        k += 1
    secs = time.perf_counter() - t0
    return {"target": target, "inputs": done, **totals, "seconds": secs, "peak_rss_mb": peak,
            "findings": findings}


def write_findings(findings: list[dict], folder: Path) -> list[Path]:
    from targets import TARGETS

    folder.mkdir(parents=True, exist_ok=True)
    best: dict[tuple, dict] = {}
    for f in findings:
        key = (f["target"], f["signature"])
        size = f.get("size") or len(json.dumps(f.get("input")))
        if key not in best or size < best[key].get("size", 10**12):
            best[key] = f | {"size": size}
        else:
            best[key]["count"] = best[key].get("count", 1) + f.get("count", 1)
    out = []
    for i, ((target, _), f) in enumerate(sorted(best.items())):
        t = TARGETS[target]
        stem = folder / f"{target}-{f['kind']}-{i}"
        if f.get("input") is not None:
            t.write_input(f["input"], stem.with_suffix(t.suffix))
        stem.with_suffix(".txt").write_text(
            f"target: {target}\nkind: {f['kind']}\nsignature: {f['signature']}\n"
            f"seen: {f.get('count', 1)} input(s)\n"
            f"replay: python tools/fuzz/fuzz.py --replay {stem.with_suffix(t.suffix)}\n\n"
            f"{f.get('detail', '')}\n", encoding="utf-8", errors="surrogatepass")
        out.append(stem)
    return out


def collect(states: list[Path], folder: Path) -> int:
    """Sum up campaigns' worker state folders (``--out`` of earlier runs, finished or
    stopped midway: a worker's ``current`` tells how far it got) and write their
    findings; prints one line per target."""
    per: dict[str, dict] = {}
    findings: list[dict] = []
    for root in states:
        for state in sorted(p for p in root.iterdir() if p.is_dir()):
            target = state.name.rsplit("-", 1)[0]
            r = per.setdefault(target, {"inputs": 0, "ok": 0, "clean": 0, "finding": 0,
                                        "workers": 0})
            r["workers"] += 1
            if (state / "result.json").exists():
                res = json.loads((state / "result.json").read_text())
                for k in ("ok", "clean", "finding"):
                    r[k] += res[k]
                r["inputs"] += res["ok"] + res["clean"] + res["finding"]
            elif (state / "current").exists():
                head = (state / "current").read_text(errors="surrogatepass").split("\n", 1)[0]
                r["inputs"] += int(head) if head.isdigit() else 0
            if (state / "findings.jsonl").exists():
                for line in (state / "findings.jsonl").read_text(
                        errors="surrogatepass").splitlines():
                    findings.append(json.loads(line))
    for t, r in sorted(per.items()):
        print(f"{t:10s} {r['inputs']:7d} inputs ({r['workers']} workers)  {r['finding']:5d} "
              f"inputs with findings")
    written = write_findings(findings, folder) if findings else []
    print(f"total: {sum(r['inputs'] for r in per.values())} inputs, {len(written)} distinct "
          f"finding(s)" + (f" written to {folder}" if written else ""))
    for p in written:
        print(f"  {p.name}: {p.with_suffix('.txt').read_text().splitlines()[2]}")
    return 1 if written else 0


def replay(path: Path) -> int:
    import traceback

    from targets import TARGETS

    target = TARGETS[path.name.split("-", 1)[0]]
    target.setup(Path(tempfile.mkdtemp(prefix="fuzz-replay-")))
    x = target.read_input(path)
    import signal

    class Hang(BaseException):  # not an OSError: the code under test must not eat it
        pass

    def on_alarm(signum, frame):
        raise Hang("hang: over 5 s of CPU or 60 s of wall clock")

    signal.signal(signal.SIGALRM, on_alarm)
    signal.signal(signal.SIGPROF, on_alarm)
    signal.setitimer(signal.ITIMER_PROF, 5.0)  # CPU seconds: a runaway computation
    signal.alarm(60)  # wall clock: a blocked read
    try:
        target.run(x)
        print("ok")
    except target.clean as exc:
        print(f"clean error: {type(exc).__name__}: {str(exc)[:500]}")
    except (Exception, Hang):  # noqa: BLE001 - show it
        traceback.print_exc()
        return 1
    return 0


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--targets", default=",".join(ALL))
    ap.add_argument("--inputs", type=int, default=1000, help="inputs per target")
    ap.add_argument("--batch", type=int, default=2000, help="inputs per worker process")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--mem-mb", type=int, default=512)
    ap.add_argument("--time-limit", type=float, default=5.0)
    ap.add_argument("--out", help="keep the workers' state here (default: a temp folder)")
    ap.add_argument("--findings", default=str(HERE / "findings"))
    ap.add_argument("--json", action="store_true", help="print the summary as JSON")
    ap.add_argument("--replay", help="run one finding's input file in-process")
    ap.add_argument("--collect", nargs="+", metavar="STATE",
                    help="sum up earlier campaigns' --out folders and write their findings")
    a = ap.parse_args(argv)
    sys.path.insert(0, str(HERE))
    sys.path.insert(0, str(ROOT))
    if a.replay:
        return replay(Path(a.replay))
    if a.collect:
        return collect([Path(p) for p in a.collect], Path(a.findings))
    targets = [t.strip() for t in a.targets.split(",") if t.strip()]
    bad = [t for t in targets if t not in ALL + ["selftest"]]
    if bad:
        ap.error(f"unknown target(s) {', '.join(bad)}; targets: {', '.join(ALL)}")
    state_root = Path(a.out) if a.out else Path(tempfile.mkdtemp(prefix="fuzz-"))
    results = []
    all_findings = []
    for t in targets:
        r = run_target(t, a.inputs, a.batch, a.seed, a.mem_mb, a.time_limit, state_root)
        results.append(r)
        all_findings.extend(r["findings"])
        if not a.json:
            print(f"{t:10s} {r['inputs']:7d} inputs  {r['ok']:7d} ok  {r['clean']:7d} clean "
                  f"errors  {r['finding']:5d} findings  {r['crashes']:3d} crashes  "
                  f"{r['seconds']:7.1f} s  peak {r['peak_rss_mb']:.0f} MB", flush=True)
    written = write_findings(all_findings, Path(a.findings)) if all_findings else []
    total = sum(r["inputs"] for r in results)
    if a.json:
        print(json.dumps({"inputs": total, "results": [
            {k: v for k, v in r.items() if k != "findings"} for r in results],
            "findings": [str(p) for p in written]}))
    else:
        print(f"total: {total} inputs, {len(written)} distinct finding(s)"
              + (f" written to {a.findings}" if written else ""))
        for p in written:
            print(f"  {p.name}: {p.with_suffix('.txt').read_text().splitlines()[2]}")
    if not a.out:
        shutil.rmtree(state_root, ignore_errors=True)
    return 1 if written else 0


if __name__ == "__main__":
    sys.exit(main())
