"""Policy search on the Acrobot swing-up vector environment: the cross-entropy method (numpy
only) trains a saturated linear policy `a = tanh(W obs + b)` (7 parameters) with one
environment per candidate, all candidates stepped in one native call per control period.

Each generation samples `population` candidates from a Gaussian over the parameters, runs
one 10 s episode of each (every candidate from the same seeded start, so they are compared on
equal terms), and refits the Gaussian to the best `elite` fraction. The reward per period is
the tip height over the reach minus a small effort cost (`flexarm.envs.tasks.SwingUp`): -1
hanging still, +1 balanced upright, so an episode's return lies in [-200, 200]. A linear
policy learns to pump energy into the swing: the population's mean return rises from about
-130 (random policies) to about -40 and the elite's to about -20 within 25 generations (the
curve is noisy: each generation starts from a new seeded state). Balancing at the top needs a
nonlinear (switching) policy, which is beyond this example.

    python examples/policy_search.py [out.png] [--generations 25]

About 10 s on two busy cores (320 000 environment steps).
"""

from __future__ import annotations

import argparse
import time

import matplotlib

matplotlib.use("Agg")
import gymnasium as gym  # noqa: E402
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

import flexarm.envs  # noqa: E402,F401  (registers the ids)


def episode_returns(envs: gym.vector.VectorEnv, params: np.ndarray, seed: int) -> np.ndarray:
    """`(population,)` returns of one episode per candidate (row of `params`, `W` then `b`)."""
    n = params.shape[0]
    w, b = params[:, :-1], params[:, -1]
    obs, _ = envs.reset(seed=[seed] * n)
    total = np.zeros(n)
    done = np.zeros(n, dtype=bool)
    while not done.all():
        actions = np.tanh(np.einsum("ij,ij->i", w, obs) + b)[:, None].astype(np.float32)
        obs, reward, terminated, truncated, _ = envs.step(actions)
        total += np.where(done, 0.0, reward)
        done |= terminated | truncated
    return total


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("out", nargs="?", default="policy_search.png")
    parser.add_argument("--generations", type=int, default=25)
    parser.add_argument("--population", type=int, default=64)
    parser.add_argument("--elite", type=float, default=0.2)
    args = parser.parse_args()

    envs = gym.make_vec("flexarm/AcrobotSwingUp-v0", num_envs=args.population)
    rng = np.random.default_rng(0)
    dim = envs.single_observation_space.shape[0] + 1
    mean, std = np.zeros(dim), np.full(dim, 1.0)
    n_elite = max(2, int(args.elite * args.population))
    history = []
    start = time.perf_counter()
    for g in range(args.generations):
        params = mean + std * rng.standard_normal((args.population, dim))
        returns = episode_returns(envs, params, seed=g)
        elite = params[np.argsort(returns)[-n_elite:]]
        # A little extra spread keeps the search from collapsing early (Szita and Lorincz 2006).
        mean, std = elite.mean(axis=0), elite.std(axis=0) + 0.05
        history.append((returns.mean(), np.sort(returns)[-n_elite:].mean(), returns.max()))
        print(f"generation {g:2d}: mean {history[-1][0]:8.1f}  elite {history[-1][1]:8.1f}  "
              f"best {history[-1][2]:8.1f}")  # fmt: skip
    elapsed = time.perf_counter() - start
    steps = args.generations * args.population * envs.unwrapped.max_episode_steps
    print(f"{steps} environment steps in {elapsed:.1f} s ({elapsed / steps * 1e6:.1f} us each)")

    h = np.array(history)
    fig, ax = plt.subplots(figsize=(6.4, 4.0), layout="constrained")
    gens = np.arange(len(h))
    ax.plot(gens, h[:, 0], label="population mean")
    ax.plot(gens, h[:, 1], label=f"elite mean (best {n_elite})")
    ax.plot(gens, h[:, 2], ":", label="best")
    ax.set_xlabel("generation")
    ax.set_ylabel("episode return (10 s, 200 periods)")
    ax.set_title("Cross-entropy method, linear policy, flexarm/AcrobotSwingUp-v0")
    ax.legend()
    ax.grid(alpha=0.3)
    fig.savefig(args.out, dpi=120)
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
