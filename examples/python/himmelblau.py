"""All four minima of Himmelblau's function, with dp-reps (python examples/python/himmelblau.py)."""

import infimix


def himmelblau(x):
    return (x[0] ** 2 + x[1] - 11) ** 2 + (x[0] + x[1] ** 2 - 7) ** 2


result = infimix.Optimizer([(-6, 6), (-6, 6)], seed=1).optimize(himmelblau)
for x, f in zip(result.x, result.values):
    print(f"x = ({x[0]: .6f}, {x[1]: .6f})   f = {f:.1e}")
print(f"{result.evaluations} evaluations; stopped: {', '.join(result.stop)}")
