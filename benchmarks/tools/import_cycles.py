"""Lists the cycles of the module import graph of Rust crates, and exits 1 when
there is one. There is an edge A -> B for every path `crate::...` or
`super::...` in the code of module A (comments and test modules aside) that
names module B or an item of it; edges between a module and its own ancestors
are left out (a child uses its parent's items by design).

    python3 benchmarks/tools/import_cycles.py crates/*/src
"""
import os
import re
import sys


def modules(root):
    """Module path (a tuple) -> file, for every .rs file under `root`."""
    mods = {}
    for dirpath, _, files in os.walk(root):
        for f in files:
            if f.endswith(".rs"):
                path = os.path.join(dirpath, f)
                parts = os.path.relpath(path, root)[:-3].split(os.sep)
                if parts[-1] in ("mod", "lib", "main"):
                    parts = parts[:-1]
                mods[tuple(parts)] = path
    return mods


def edges(mods):
    """Module -> the modules its code names (ancestors and itself aside)."""
    def owner(path):
        for i in range(len(path), 0, -1):
            if tuple(path[:i]) in mods:
                return tuple(path[:i])
        return ()

    out = {}
    for m, path in mods.items():
        text = open(path).read()
        text = re.sub(r"#\[cfg\(test\)\]\s*mod tests \{.*", "", text, flags=re.S)
        text = re.sub(r"//[^\n]*", "", text)
        for hit in re.finditer(r"\b(crate|super)((?:::[A-Za-z_][A-Za-z0-9_]*)+)", text):
            rest = [s for s in hit.group(2).split("::") if s]
            target = owner(rest if hit.group(1) == "crate" else list(m[:-1]) + rest)
            if not target or m[: len(target)] == target or target[: len(m)] == m:
                continue
            out.setdefault(m, set()).add(target)
    return out


def strongly_connected(nodes, graph):
    """Tarjan's strongly connected components of more than one node."""
    index, low, stack, on, found, counter = {}, {}, [], set(), [], [0]

    def visit(v):
        index[v] = low[v] = counter[0]
        counter[0] += 1
        stack.append(v)
        on.add(v)
        for w in graph.get(v, ()):
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            comp = []
            while True:
                w = stack.pop()
                on.discard(w)
                comp.append(w)
                if w == v:
                    break
            if len(comp) > 1:
                found.append(comp)

    sys.setrecursionlimit(10000)
    for v in nodes:
        if v not in index:
            visit(v)
    return found


def main():
    total = 0
    for root in sys.argv[1:]:
        mods = modules(root)
        graph = edges(mods)
        comps = strongly_connected(list(mods), graph)
        for comp in comps:
            print(f"{root}: cycle among", ", ".join("::".join(x) for x in sorted(comp)))
            for a in comp:
                for b in sorted(graph.get(a, ())):
                    if b in comp:
                        print("   ", "::".join(a), "->", "::".join(b))
        print(f"{root}: {len(comps)} cycles among {len(mods)} modules")
        total += len(comps)
    sys.exit(1 if total else 0)


if __name__ == "__main__":
    main()
