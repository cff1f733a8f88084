"""Continues each committed version-1 state file with the release that wrote
them (Himmelblau's -f computed as awk does), for up to 5 tells, and records
every asked batch and the final status: the expected results for
tests/library/persist.rs."""
import json, os, shutil, subprocess, sys, tempfile
BIN = sys.argv[1]
src = "fuzz/seeds/state"
out = "crates/infimix/tests/data/v1"
for name in sorted(os.listdir(src)):
    tmp = tempfile.mkdtemp()
    state = os.path.join(tmp, "s.json")
    shutil.copy(os.path.join(src, name), state)
    steps = []
    for step in range(5):
        x = subprocess.run([BIN, "--quiet", "ask", "--state", state], capture_output=True, text=True, check=True).stdout
        rows = [[float(v) for v in line.split(",")] for line in x.splitlines() if line.strip()]
        if not rows:
            break
        # the same arithmetic as examples/asktell_loop.sh's awk
        r = []
        for p in rows:
            a = p[0]*p[0] + p[1] - 11; b = p[0] + p[1]*p[1] - 7
            r.append(-(a*a + b*b))
        with open(os.path.join(tmp, "r.csv"), "w") as f:
            f.write("".join("%.17g\n" % v for v in r))
        subprocess.run([BIN, "--quiet", "tell", "--state", state, "--rewards", os.path.join(tmp, "r.csv")], check=True)
        steps.append(rows)
    status = json.loads(subprocess.run([BIN, "status", "--state", state, "--json"], capture_output=True, text=True, check=True).stdout)
    keep = {k: status[k] for k in ["algorithm", "iteration", "evaluations", "finished", "stop_reasons", "pending", "solutions", "best"]}
    json.dump({"file": name, "batches": steps, "status": keep}, open(os.path.join(out, name), "w"))
    print(name, len(steps), status["evaluations"], len(status["solutions"]))
