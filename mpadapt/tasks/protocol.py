"""The task protocol: what mpadapt needs from a task, so that your own problem runs without forking the package.

The shortest way is to subclass :class:`mpadapt.tasks.Task` and implement
:meth:`~mpadapt.tasks.Task.evaluate_weights`; every optional member then has its
default.  Any object with the four required members works too: :func:`as_task`
wraps it (``task=custom`` and the ``mpadapt.tasks`` entry points call it).

Required
--------
``name`` : str
    Shown in logs and manifests (the run config keeps the registered name).
``dim_w`` : int
    Dimension of the parameter vector ``w`` (e.g. ``n_dofs * n_basis`` primitive weights).
``demo_policy`` : :class:`~mpadapt.gaussian.Gaussian` of dimension ``dim_w``
    ``pi_d``, the demonstration prior: the target of ``KL(pi || pi_d)`` and, by
    default, the initial policy.  Give it a stated scale (a Gaussian fitted to a
    few demonstrations is nearly singular; see :mod:`mpadapt.primitives`).
``evaluate(w, a=None, rng=None)`` -> mapping of per-sample arrays
    A *batch*: ``w`` has shape (n, dim_w) and every returned array has n rows.
    ``"reward"`` (n,) float, maximised, is required.  The store keeps:

    - ``"collision"`` (n,) bool, if ``has_collisions`` is True: the collision rate per
      iteration (``metrics.parquet``) and ``collision_free_rate`` per policy (``eval.parquet``);
    - ``"success"`` (n,) bool: ``success_rate`` in both;
    - every other 1-D numeric array of n values, e.g. ``"distance"``: its mean over the
      evaluation samples (``distance_mean``) and its value at the policy's mean
      (``distance_at_mean``) in ``eval.parquet``.

    ``a`` and ``rng`` are only passed to tasks with activations (see below).

Optional (defaults of :class:`~mpadapt.tasks.Task`)
----------------------------------------------------
``describe()`` -> dict
    A few facts for logs (default: name, dim_w, dim_a).
``init_policy_w()`` -> Gaussian
    The initial ``pi(w)`` (default: ``demo_policy``).
``demo_replay`` : Gaussian
    What replaying the demonstrations samples (default: ``demo_policy``).
``has_collisions`` : bool (default False); ``forced_zero`` : bool array or None;
``basis``, ``n_dofs``
    A primitive basis (:class:`mpadapt.primitives.Basis`) makes the runner report KLs
    between trajectories (``kl_traj``) as well as between weights.
``activation``, ``n_dofs``, ``demo_replay``
    Activations, for the Adapter's second sub-policy ``lambda(a)`` (``algorithm=adapter``; without them use
    ``algorithm=reps`` or ``algorithm=cmaes``).  ``activation`` is a
    :class:`mpadapt.combination.ActivationMap` that maps activation parameters ``a`` (n, dim_a) to one
    activation per weight in [0, 1] (1: the adapted primitive, 0: the demonstrated one); ``per_basis`` gives
    one per basis function shared by the joints, so the weights must be joint-major
    (``w.reshape(n_dofs, n_basis)``).  :meth:`~mpadapt.tasks.Task.evaluate` with ``a`` and ``rng`` then
    scores the combined weights ``A w + (1 - A) w_d`` of eq. 2.10, ``w_d`` a fresh sample of
    ``demo_replay`` per sample, through your ``evaluate_weights``; ``init_policy_a()`` (from the map's
    ``init_mean``, ``init_std``) and ``combined_policy(policy_w, a_mean)`` (pi+) come from Task.  The members
    that give a task activations (``examples/activation_task.py`` is the complete task, run by the tests with
    ``algorithm=adapter``)::

        from mpadapt.combination import ActivationMap

        class CircleReachWithActivations(Task):
            name, has_collisions = "circle_reach_activations", True

            def __init__(self, n_via=6, disc=(0.8, 1.56, 0.2), demo_std=0.02, prior_std=0.2):
                self.n_via, self.n_dofs, self.dim_w = int(n_via), 2, 2 * int(n_via)
                demo = np.linspace([0.0, 1.0], [1.2, 1.0], self.n_via).T   # (2 joints, n_via)
                self.demo_policy = Gaussian(demo.ravel(), prior_std**2 * np.eye(self.dim_w))
                self.demo_replay = Gaussian(demo.ravel(), demo_std**2 * np.eye(self.dim_w))
                self.activation = ActivationMap("per_basis", n_dofs=2, n_basis=self.n_via,
                                                binarize=True, pin_ends=True)
                ...

            def evaluate_weights(self, w):   # w: the combined weights, shape (n, dim_w)
                ...                          # {"reward": ..., "collision": ..., "success": ...}

Constructor arguments are the task's ``task.*`` config keys (``task.params.*``
with ``task=custom``); use plain values (numbers, strings, lists) so that they
can be given on the command line and hashed into the run id.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any, Protocol, runtime_checkable

import numpy as np

from ..gaussian import Gaussian
from .base import Task

__all__ = ["TaskProtocol", "REQUIRED", "as_task", "check_task"]

#: members every task must have
REQUIRED = ("name", "dim_w", "demo_policy", "evaluate")


@runtime_checkable
class TaskProtocol(Protocol):
    """The required members of a task (see the module docstring for the optional ones)."""

    name: str
    dim_w: int
    demo_policy: Gaussian

    def evaluate(self, w: np.ndarray, a: np.ndarray | None = None,
                 rng: np.random.Generator | None = None) -> Mapping[str, np.ndarray]:
        """Score a batch ``w`` (n, dim_w): ``{"reward": (n,), ...}``."""

    def describe(self) -> dict[str, Any]:
        """A few facts for logs and manifests."""


class _Wrapped(Task):
    """A protocol object that does not subclass Task, given Task's defaults for what it lacks."""

    def __init__(self, obj):
        self._obj = obj
        self.name = str(obj.name)
        self.dim_w = int(obj.dim_w)
        self.demo_policy = obj.demo_policy
        for attr in ("activation", "forced_zero", "basis", "n_dofs", "has_collisions"):
            if hasattr(obj, attr):
                setattr(self, attr, getattr(obj, attr))
        if hasattr(obj, "demo_replay"):
            self.demo_replay = obj.demo_replay

    def evaluate_weights(self, w):
        return self._obj.evaluate(w)

    def evaluate(self, w, a=None, rng=None):
        if a is not None and self.activation is not None:
            return self._obj.evaluate(w, a, rng)
        return super().evaluate(w)

    def init_policy_w(self):
        return self._obj.init_policy_w() if hasattr(self._obj, "init_policy_w") else super().init_policy_w()

    def describe(self):
        return self._obj.describe() if hasattr(self._obj, "describe") else super().describe()

    def __getattr__(self, attr):  # anything else (e.g. plotting helpers) from the wrapped object
        if attr.startswith("__") or attr == "_obj":
            raise AttributeError(attr)
        return getattr(self.__dict__["_obj"], attr)


def check_task(task, where="task"):
    """Raise ValueError naming what ``task`` lacks or gets wrong (dimensions, prior, a batch reward)."""
    missing = [m for m in REQUIRED if not hasattr(task, m)]
    if missing:
        raise ValueError(f"{where} lacks {', '.join(missing)}; a task needs {', '.join(REQUIRED)} "
                         "(see mpadapt.tasks.protocol)")
    dim = task.dim_w
    if isinstance(dim, bool) or not isinstance(dim, (int, np.integer)) or dim < 1:
        raise ValueError(f"{where}.dim_w={dim!r} is not allowed; allowed: an integer >= 1")
    prior = task.demo_policy
    if not isinstance(prior, Gaussian):
        raise ValueError(f"{where}.demo_policy is a {type(prior).__name__}; allowed: an mpadapt.Gaussian")
    if prior.dim != dim:
        raise ValueError(f"{where}.demo_policy has dimension {prior.dim}, dim_w is {dim}")
    out = task.evaluate(prior.mean[None, :].repeat(2, axis=0))
    if not isinstance(out, Mapping) or "reward" not in out:
        raise ValueError(f"{where}.evaluate must return a mapping with 'reward'; got {type(out).__name__}")
    reward = np.asarray(out["reward"])
    if reward.shape != (2,):
        raise ValueError(f"{where}.evaluate is not batched: 'reward' of 2 samples has shape {reward.shape}, "
                         "expected (2,)")


def as_task(obj, where="task"):
    """``obj`` as a :class:`~mpadapt.tasks.Task` (checked; wrapped if it only follows the protocol)."""
    check_task(obj, where)
    return obj if isinstance(obj, Task) else _Wrapped(obj)
