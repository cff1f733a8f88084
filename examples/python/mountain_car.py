"""MountainCarContinuous-v0 has two ways up: swing left first, or right first.

The car is too weak to drive up the right hill directly; it must rock back and
forth. The policy here is a small open-loop force schedule, three numbers in
[-1, 1]: the force during steps 0-39, 40-79 and from step 80 on. dp-reps
(infinite-mixture REPS) searches the schedules and keeps one solution per
strategy it finds; each is shown with its first swing's direction, its return
(the environment's: 100 for reaching the flag, minus 0.1 per unit of squared
force) and the steps it took, averaged over three starting positions.

    pip install ./crates/infimix-py gymnasium     # from the checkout
    python examples/python/mountain_car.py           # under a minute on two cores
"""

import sys
from concurrent.futures import ProcessPoolExecutor

import gymnasium as gym
import numpy as np

import infimix

PHASE = 40  # steps per phase of the force schedule
STARTS = (0, 1, 2)  # the environment's reset seeds: three starting positions


def rollout(schedule, start):
    """One episode of the schedule: (return, steps, first swing: -1 left / +1 right)."""
    env = gym.make("MountainCarContinuous-v0")
    obs, _ = env.reset(seed=start)
    x0, total, swing = obs[0], 0.0, 0
    for t in range(env.spec.max_episode_steps):
        force = schedule[min(t // PHASE, len(schedule) - 1)]
        obs, reward, terminated, truncated, _ = env.step(np.array([force], dtype=np.float32))
        total += reward
        if swing == 0 and abs(obs[0] - x0) > 0.1:
            swing = int(np.sign(obs[0] - x0))
        if terminated or truncated:
            break
    env.close()
    return total, t + 1, swing


def mean_return(schedule):
    """The objective: the mean return over the starting positions (maximised)."""
    return float(np.mean([rollout(schedule, s)[0] for s in STARTS]))


def main(seed=0):
    # report_tolerance: report every strategy whose return is within 5 of the
    # best one (the default, 1e-3, reports only the best return's equals).
    opt = infimix.Optimizer(
        [(-1.0, 1.0)] * 3, seed=seed, budget=6_000, maximize=True, report_tolerance=5.0
    )
    with ProcessPoolExecutor() as pool:
        result = opt.optimize(mean_return, executor=pool)
    print(f"dp-reps, seed {seed}: {result.evaluations} schedules evaluated, stop: {list(result.stop)}")
    print(f"{len(result.x)} solutions (force in steps 0-39, 40-79, 80-):")
    for x, weight in zip(result.x, result.weights):
        runs = [rollout(x, s) for s in STARTS]
        ret = np.mean([r[0] for r in runs])
        steps = np.mean([r[1] for r in runs])
        swings = {"left" if r[2] < 0 else "right" if r[2] > 0 else "none" for r in runs}
        solved = all(r[0] > 0 for r in runs)
        print(
            f"  {np.array2string(x, precision=2, sign=' ')}  first swing {'/'.join(sorted(swings)):5}"
            f"  return {ret:6.2f}  steps {steps:5.0f}  {'reaches the flag' if solved else 'fails'}"
            f"  (weight {weight:.2f})"
        )
    return result


if __name__ == "__main__":
    main(int(sys.argv[1]) if len(sys.argv) > 1 else 0)
