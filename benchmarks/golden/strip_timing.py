"""Removes wall-clock fields from the JSON and CSV outputs of golden.sh, and
writes the output directory's own path as OUT, in place."""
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
    if isinstance(v, str):
        return v.replace(OUT, "OUT")
    return v


root = pathlib.Path(sys.argv[1])
OUT = str(pathlib.Path(sys.argv[2] if len(sys.argv) > 2 else sys.argv[1]).resolve())
for p in root.rglob("*.json"):
    p.write_text(json.dumps(strip(json.loads(p.read_text())), indent=1, sort_keys=True) + "\n")
for p in root.rglob("*.csv"):
    rows = list(csv.reader(p.read_text().splitlines()))
    if rows and any(timing(h) for h in rows[0]):
        keep = [i for i, h in enumerate(rows[0]) if not timing(h)]
        p.write_text("".join(",".join(r[i] for i in keep) + "\n" for r in rows))
