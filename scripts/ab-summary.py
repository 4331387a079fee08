#!/usr/bin/env python3
"""Medians of an A/B benchmark run (scripts/ab-bench.sh): per benchmark and side (A = the
old build, B = the new), the median seconds over the rounds and the largest peak MB.
Usage: scripts/ab-summary.py OUT_DIR [NOTE] > summary.json"""
import glob, json, os, re, statistics, sys

out = sys.argv[1]
rows = {}
def add(key, side, seconds, peak):
    r = rows.setdefault(key, {"A": {"seconds": [], "peak_mb": 0.0}, "B": {"seconds": [], "peak_mb": 0.0}})
    r[side]["seconds"].append(seconds)
    r[side]["peak_mb"] = max(r[side]["peak_mb"], peak)

machine = None
for f in sorted(glob.glob(os.path.join(out, "*.json"))):
    m = re.match(r"(.+)_([AB])_(\d+)\.json$", os.path.basename(f))
    if not m:
        continue
    name, side = m.group(1), m.group(2)
    d = json.load(open(f))
    machine = machine or d.get("machine")
    if name.startswith("synth_"):
        for run in d["runs"]:
            add(f"{name} {run['size']}^3", side, run["seconds"], run["peak_mb"])
    elif name == "guided":
        for mode, v in d["modes"].items():
            add(f"guided scm {mode}", side, v["seconds_median"], v.get("peak_memory_mb", 0))
    elif name == "demo":
        add("demo", side, d["seconds_median"], d.get("peak_memory_mb", 0))

summary = {"machine": machine, "note": sys.argv[2] if len(sys.argv) > 2 else "", "rows": {}}
for key, r in rows.items():
    a, b = statistics.median(r["A"]["seconds"]), statistics.median(r["B"]["seconds"])
    summary["rows"][key] = {"old_median_s": a, "new_median_s": b, "new_over_old": b / a if a else None,
                            "old_runs_s": r["A"]["seconds"], "new_runs_s": r["B"]["seconds"],
                            "old_peak_mb": r["A"]["peak_mb"], "new_peak_mb": r["B"]["peak_mb"]}
json.dump(summary, sys.stdout, indent=1)
print()
