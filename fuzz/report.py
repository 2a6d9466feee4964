"""Runs every fuzz target for a bounded time and reports what it did.

Each target starts from a copy of its committed seed corpus
(`fuzz/corpus/<target>/`, copied to `<out>/corpus/<target>/`, so the
committed seeds stay as they are), runs under libFuzzer through
`cargo fuzz run` for `--seconds`, and reports its executions, executions
per second, coverage (libFuzzer's `cov`: edges; `ft`: features), the
corpus it grew and any crash. Any crash (a panic, an abort, a timeout, an
out-of-memory) fails the command with the crashing input's path: that
input becomes a regression test.

    python3 fuzz/report.py --seconds 20 --out target/fuzz          # CI
    python3 fuzz/report.py --seconds 600 --out target/fuzz --md docs/generated/fuzz.md

Needs the nightly toolchain and cargo-fuzz (`cargo install cargo-fuzz`).
"""

from __future__ import annotations

import argparse
import json
import re
import shutil
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
TARGETS = {
    "cdr": "the node's CDR decoders (Twist, TwistStamped, Odometry, OccupancyGrid, LaserScan, "
           "TFMessage, DiagnosticStatus, DiagnosticArray, MarkerArray, and its topic dispatch), with an encode/decode fixed point",
    "node_config": "the node's YAML configuration, parsed and validated, with its Zenoh TLS "
                   "entries and access list",
    "map_yaml": "map_server YAML",
    "map_image": "map images (PGM, PNG) decoded and classified in each mode",
    "world_json": "world JSON, with a JSON round trip",
    "safety_node": "the node's logic on hostile event sequences (odometry, commands, raw payloads "
                   "on every topic, map rebuilds, ticks at fuzzed times): every command finite, "
                   "within the limits, zero on a stop",
    "constructors": "every public constructor of the library crates on hostile values (models, CLFs "
                    "and the CARE, worlds, margin maps, the filter with its timing and model error, "
                    "the predictor, occupancy grids, distance fields, the LiDAR, the rolling window, the footprint "
                    "cover: its disks, point clearances, heading layers and their filter), "
                    "and what each builds used at once",
}
STATS = re.compile(r"#(\d+)\s+DONE\s+cov: (\d+) ft: (\d+) corp: (\d+)/(\S+)")


def run(target: str, seconds: int, out: Path) -> dict:
    corpus = out / "corpus" / target
    if corpus.exists():
        shutil.rmtree(corpus)
    shutil.copytree(ROOT / "fuzz" / "corpus" / target, corpus)
    artifacts = out / "artifacts" / target
    artifacts.mkdir(parents=True, exist_ok=True)
    seeds = len(list(corpus.iterdir()))
    t0 = time.monotonic()
    p = subprocess.run(
        ["cargo", "+nightly", "fuzz", "run", "-O", "-s", "none", target, str(corpus), "--",
         f"-max_total_time={seconds}", "-rss_limit_mb=2048", "-timeout=10",
         f"-artifact_prefix={artifacts}/", "-print_final_stats=1"],
        cwd=ROOT, capture_output=True, text=True,
    )
    wall = time.monotonic() - t0
    m = STATS.search(p.stderr)
    crashes = sorted(str(a) for a in artifacts.iterdir())
    result = {
        "target": target,
        "what": TARGETS[target],
        "seconds": seconds,
        "wall_s": round(wall, 1),
        "seeds": seeds,
        "exit_code": p.returncode,
        "crashes": crashes,
    }
    if m:
        result |= {"executions": int(m[1]), "cov": int(m[2]), "ft": int(m[3]), "corpus": int(m[4]),
                   "exec_per_s": round(int(m[1]) / seconds)}
    else:
        result["stderr_tail"] = p.stderr[-2000:]
    return result


def write_md(md: Path, results: list[dict]) -> None:
    """The table of `md`, merged with the runs kept beside it
    (`md` with `.json`): a target run now replaces its earlier row."""
    kept = md.with_suffix(".json")
    rows_by = {r["target"]: r for r in (json.loads(kept.read_text()) if kept.exists() else [])}
    rows_by |= {r["target"]: {k: v for k, v in r.items() if k != "stderr_tail"} for r in results}
    merged = [rows_by[t] for t in TARGETS if t in rows_by]
    rows = ["| target | what it runs on | seconds | executions | exec/s | coverage (edges / features) | corpus (from seeds) | crashes |",
            "|---|---|---|---|---|---|---|---|"]
    for r in merged:
        rows.append(f"| `{r['target']}` | {r['what']} | {r['seconds']} | {r.get('executions', 0):,} | "
                    f"{r.get('exec_per_s', 0):,} | {r.get('cov', 0):,} / {r.get('ft', 0):,} | "
                    f"{r.get('corpus', 0):,} (from {r['seeds']}) | {len(r['crashes'])} |")
    rows += ["", "Each target ran for the seconds shown under libFuzzer (cargo-fuzz, no sanitizer: the "
             "crates forbid `unsafe`), on one core, from the committed seeds. Written by "
             f"`python3 fuzz/report.py --seconds N --md {md} [targets]` (the rows of targets not "
             f"run are kept from `{kept.name}`).", ""]
    md.parent.mkdir(parents=True, exist_ok=True)
    kept.write_text(json.dumps(merged, indent=2) + "\n")
    md.write_text("\n".join(rows))


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seconds", type=int, default=20)
    ap.add_argument("--out", type=Path, default=ROOT / "target" / "fuzz")
    ap.add_argument("--md", type=Path, help="also write the table as markdown here")
    ap.add_argument("targets", nargs="*", default=list(TARGETS))
    a = ap.parse_args()
    a.out.mkdir(parents=True, exist_ok=True)
    build = subprocess.run(["cargo", "+nightly", "fuzz", "build", "-O", "-s", "none"], cwd=ROOT)
    if build.returncode:
        return build.returncode
    results = []
    for t in a.targets:
        r = run(t, a.seconds, a.out)
        print(json.dumps(r))
        results.append(r)
    (a.out / "fuzz.json").write_text(json.dumps(results, indent=2))
    if a.md:
        write_md(a.md, results)
    bad = [r for r in results if r["crashes"] or r["exit_code"] != 0 or "executions" not in r]
    for r in bad:
        print(f"fuzz target {r['target']} failed: exit {r['exit_code']}, crashes {r['crashes']}", file=sys.stderr)
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main())
