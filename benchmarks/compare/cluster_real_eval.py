"""infimix on the real data sets that `clustering_real.py` exports, with the defaults of
`infimix cluster` (nothing changed but --method and --seed), next to the peers it
measured: a Markdown table of the median ARI over the seeds, the clusters found and
the seconds per fit.

    python benchmarks/compare/clustering_real.py --data /tmp/infimix-real
    cargo build --release -p infimix-cli
    python benchmarks/compare/cluster_real_eval.py --data /tmp/infimix-real \\
        --bin target/release/infimix

It also fits `--gaussians` (500 points of one standard Gaussian in each of the given
dimensions), where the right answer is one cluster. Needs numpy and scikit-learn (for
the ARI), as clustering_real.py does.
"""

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time

import numpy as np


def fit(bin_path, csv, method, seed):
    """Labels and seconds of one `infimix cluster` run."""
    with tempfile.TemporaryDirectory() as tmp:
        out = os.path.join(tmp, "labels.txt")
        t = time.perf_counter()
        p = subprocess.run(
            [bin_path, "cluster", "-q", "--input", csv, "--labels", out,
             "--method", method, "--seed", str(seed)],
            capture_output=True, text=True,
        )
        seconds = time.perf_counter() - t
        if p.returncode != 0:
            raise RuntimeError(f"infimix cluster failed on {csv}: {p.stderr.strip()}")
        return np.loadtxt(out, dtype=int), seconds


def main():
    from sklearn.metrics import adjusted_rand_score

    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--data", required=True, help="the directory clustering_real.py wrote")
    ap.add_argument("--bin", default="target/release/infimix", help="the infimix binary")
    ap.add_argument("--seeds", default="0,1,2")
    ap.add_argument("--sets", default=None, help="comma-separated data set names (default: all)")
    ap.add_argument("--gaussians", default="2,5,10,20,50,100",
                    help="dimensions of the one-Gaussian check ('' for none)")
    args = ap.parse_args()
    seeds = [int(s) for s in args.seeds.split(",")]
    peers_path = os.path.join(args.data, "peers.json")
    peers = json.load(open(peers_path))["peers"] if os.path.exists(peers_path) else {}
    names = sorted(f[:-4] for f in os.listdir(args.data) if f.endswith(".csv"))
    if args.sets:
        names = [n for n in names if n in args.sets.split(",")]
    print("| data | Gibbs ARI (K) | s | VI ARI (K) | s | best peer ARI |")
    print("|---|---|---|---|---|---|")
    for name in names:
        y = np.loadtxt(os.path.join(args.data, name + ".labels"), dtype=int)
        csv = os.path.join(args.data, name + ".csv")
        cells = []
        for method in ["gibbs", "vi"]:
            runs = [fit(args.bin, csv, method, s) for s in seeds]
            aris = [adjusted_rand_score(y, lab) for lab, _ in runs]
            ks = [len(np.unique(lab)) for lab, _ in runs]
            med = int(np.argsort(aris)[len(aris) // 2])
            cells.append(f"{aris[med]:.3f} ({ks[med]})")
            cells.append(f"{np.mean([s for _, s in runs]):.1f}")
        best = ""
        if name in peers:
            row = peers[name]
            cands = [float(np.median([r["ari"] for r in row[k]])) for k in ("bgmm", "gmm_bic")]
            if isinstance(row.get("mclust"), dict) and "ari" in row["mclust"]:
                cands.append(row["mclust"]["ari"])
            best = f"{max(cands):.3f}"
        print(f"| {name} | " + " | ".join(cells) + f" | {best} |", flush=True)
    dims = [int(v) for v in args.gaussians.split(",") if v]
    if dims:
        print("\n| one Gaussian, 500 points, d | Gibbs clusters | VI clusters |")
        print("|---|---|---|")
    rng = np.random.default_rng(0)
    for d in dims:
        with tempfile.TemporaryDirectory() as tmp:
            csv = os.path.join(tmp, "x.csv")
            np.savetxt(csv, rng.standard_normal((500, d)), delimiter=",")
            ks = [len(np.unique(fit(args.bin, csv, m, 0)[0])) for m in ("gibbs", "vi")]
        print(f"| {d} | {ks[0]} | {ks[1]} |", flush=True)


if __name__ == "__main__":
    sys.exit(main())
