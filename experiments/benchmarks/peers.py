"""Peer timings for ``mpadapt bench``, run by the *peer* interpreter (MushroomRL 1.10, fancy_gym 0.3).

This file imports neither mpadapt nor anything it needs beyond numpy: MushroomRL 1.10.2 pins
numpy 1.24, so the peers live in their own virtual environment and ``mpadapt bench --peer-python
PATH`` runs this script there in a subprocess::

    python peers.py '{"cases": [{"kind": "reps", "d": 60, "n": 250, "seed": 0, "iterations": 15,
                                  "epsilon": 0.5}]}'

It prints one JSON object: ``{"versions": {...}, "results": [...]}``, one result per case, in order.

- ``reps``: MushroomRL's ``REPS._update`` alone (sampling done outside it, as the issue measured), on
  a ``GaussianCholeskyDistribution`` starting at N(0, I), the reward ``-||x - x*||^2`` with
  ``x* = default_rng(seed).standard_normal(d)`` and the samples ``mean + L z`` drawn from
  ``default_rng(seed + 1)``: the same problem, sizes and seeds as the mpadapt rows.  A
  ``LinAlgError`` ends the case; its iteration is reported.
- ``hole_reach``: fancy_gym's ``HoleReacherEnv`` (5 links, hole at x = 2, 0.6 m wide, 1 m deep):
  rollouts per second, one rollout being ``reset`` plus ``n_steps`` ``step`` calls with random
  joint velocities.
"""

from __future__ import annotations

import json
import sys
import time


def versions():
    out = {"python": sys.version.split()[0]}
    for name in ("numpy", "mushroom_rl", "fancy_gym", "gymnasium"):
        try:
            mod = __import__(name)
            out[name] = getattr(mod, "__version__", "?")
        except Exception as exc:  # noqa: BLE001  (a peer that cannot be imported is reported, not fatal)
            out[name] = None
            out[name + "_error"] = f"{type(exc).__name__}: {exc}"[:200]
    return out


def reps_case(d, n, seed, iterations, epsilon):
    import numpy as np
    from mushroom_rl.algorithms.policy_search import REPS
    from mushroom_rl.distributions import GaussianCholeskyDistribution

    x_star = np.random.default_rng(seed).standard_normal(d)
    rng = np.random.default_rng(seed + 1)
    dist = GaussianCholeskyDistribution(np.zeros(d), np.eye(d))
    agent = REPS.__new__(REPS)  # _update needs only these two attributes (no MDP, no policy)
    agent.distribution = dist
    agent._eps = lambda: epsilon
    times, crashed = [], None
    for it in range(iterations):
        theta = dist._mu + rng.standard_normal((n, d)) @ dist._chol_sigma.T
        jep = -np.sum((theta - x_star) ** 2, axis=1)
        t0 = time.process_time()  # CPU seconds, as mpadapt's rows (BLAS pinned to one thread)
        try:
            agent._update(jep, theta)
        except np.linalg.LinAlgError as exc:
            crashed = {"iteration": it + 1, "error": f"LinAlgError: {exc}"}
            break
        times.append(time.process_time() - t0)
    return {"times": times, "crashed": crashed}


def hole_reach_case(n_rollouts, n_steps, seed):
    import numpy as np
    from fancy_gym.envs.classic_control.hole_reacher.hole_reacher import HoleReacherEnv

    env = HoleReacherEnv(n_links=5, hole_x=2.0, hole_depth=1.0, hole_width=0.6, allow_wall_collision=True,
                         allow_self_collision=True)
    rng = np.random.default_rng(seed)
    actions = rng.normal(0.0, 0.1, size=(n_steps, 5))
    env.reset(seed=seed)
    times = []
    for _ in range(n_rollouts):
        t0 = time.process_time()
        env.reset(seed=seed)
        for t in range(n_steps):
            env.step(actions[t])
        times.append(time.process_time() - t0)
    return {"times": times}


def main(argv):
    if len(argv) > 1 and argv[1] in ("-h", "--help"):
        print("\n\n".join(__doc__.split("\n\n")[1:3]))  # the usage paragraphs of the module docstring
        return
    try:
        spec = json.loads(argv[1]) if len(argv) > 1 else {"cases": []}
    except json.JSONDecodeError as exc:
        sys.exit(f"peers.py: the argument must be a JSON object of cases ({exc}); see --help")
    vers = versions()
    results = []
    for case in spec.get("cases", []):
        kind = case.get("kind")
        try:
            if kind == "reps":
                if vers.get("mushroom_rl") is None:
                    results.append({"error": "peer not installed: mushroom_rl"})
                    continue
                results.append(reps_case(case["d"], case["n"], case["seed"], case["iterations"], case["epsilon"]))
            elif kind == "hole_reach":
                if vers.get("fancy_gym") is None:
                    results.append({"error": "peer not installed: fancy_gym"})
                    continue
                results.append(hole_reach_case(case["n_rollouts"], case["n_steps"], case["seed"]))
            else:
                results.append({"error": f"unknown case kind {kind!r}"})
        except Exception as exc:  # noqa: BLE001  (reported in the table, the other cases still run)
            results.append({"error": f"{type(exc).__name__}: {exc}"[:300]})
    print(json.dumps({"versions": vers, "results": results}))
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
