"""Removes wall-clock fields from the JSON and CSV outputs of golden.sh, in place."""
import csv
import json
import pathlib
import sys

TIMING = ("seconds", "wall", "time", "_s", "elapsed")


def timing(key):
    k = key.lower()
    return any(t in k for t in TIMING)


def strip(v):
    if isinstance(v, dict):
        return {k: strip(x) for k, x in v.items() if not timing(k)}
    if isinstance(v, list):
        return [strip(x) for x in v]
    return v


root = pathlib.Path(sys.argv[1])
for p in root.rglob("*.json"):
    p.write_text(json.dumps(strip(json.loads(p.read_text())), indent=1, sort_keys=True) + "\n")
for p in root.rglob("*.csv"):
    rows = list(csv.reader(p.read_text().splitlines()))
    if rows and any(timing(h) for h in rows[0]):
        keep = [i for i, h in enumerate(rows[0]) if not timing(h)]
        p.write_text("".join(",".join(r[i] for i in keep) + "\n" for r in rows))
