"""The method protocol: what the runner needs from an optimiser, stated once (as pycma's ``OOOptimizer``).

A method is a subclass of :class:`Method`.  :class:`mpadapt.reps.REPS`,
:class:`mpadapt.adapter.Adapter` and :class:`mpadapt.cmaes.CMAES` are the ones of
this package; ``algorithm=NAME`` finds a method through :mod:`mpadapt.methods`.

Building: ``cls.from_task(task, **keys)``
-----------------------------------------
The parameters of :meth:`Method.from_task` after ``task`` (by default those of the
constructor) are the contract, read in one place (:func:`method_spec`):

- a parameter named after a run key (:data:`RUN_KEYS`: ``gamma``, ``epsilon_w``,
  ``epsilon_a``, ``delta``, ``n_samples``, ``n_iterations``) receives that top-level
  config key;
- every other parameter is an ``algorithm.*`` key, with its default as the key's default
  (``conf/algorithm/NAME.yaml`` repeats them for Hydra and ``--help``).

A method *reads* the run keys it takes, plus ``n_samples`` and ``n_iterations`` when it
asks for rollouts.  A run's identity (its run_id) holds only the run keys its method reads:
``algorithm=cmaes epsilon=0.5,1.0`` is one run.  ``seed``, ``eval_samples``, ``task.*``
and ``algorithm.*`` belong to every run.

Sampling methods (``rollouts = True``)
--------------------------------------
Each iteration the runner calls

``ask(n, rng)``
    ``w``, shape (m, dim_w), if ``policy_a`` is None; else ``(w, a)`` with ``a`` of shape
    (m, dim_a).  ``m >= n``: the first ``n`` rows are the iteration's samples, rows beyond
    them are further evaluations the method asks for (the Adapter's ``mean`` estimator
    asks for ``3 n``).  ``rng`` is the run's generator; draw every random number from it.
``tell(w, rewards)`` or ``tell(w, a, rewards)``
    The rows of the last ``ask``, unchanged, with the task's rewards, shape (m,)
    (maximised); returns ``info``.

Rollout-free methods (``rollouts = False``)
-------------------------------------------
The runner calls ``solve(rng)`` once instead of the loop (ProMP conditioning needs no
rollouts; Constrained ProMPs optimise the Gaussian directly) and stores one metrics row
(iteration 1) with the same columns as every method: NaN where a column does not apply
(``reward_mean``, ``reward_max``, ``collision_rate``, ``success_rate``: there are no
samples; ``evaluate_s`` is 0).  Such a method does not read ``n_samples`` and
``n_iterations``.  Its policy is evaluated like every other: ``eval.parquet`` holds the
task's ``evaluate`` of ``eval_samples`` samples of it.

The current policy
------------------
``policy``
    :class:`~mpadapt.gaussian.Gaussian`, ``pi(w)``.
``policy_a``
    :class:`~mpadapt.gaussian.Gaussian` ``lambda(a)`` or None (the default).  It says what
    the method samples: with ``policy_a`` the task scores the combined primitive of
    ``(w, a)`` (eq. 2.10) and the runner stores ``pi+``.

The ``info`` schema
-------------------
``tell`` and ``solve`` return a mapping; the metrics table keeps these keys
(:data:`INFO_KEYS`), NaN for those it lacks (``update``: ``"ok"``; ``kl_target``: the
runner computes ``KL(pi(w) || pi_d)``).  "Of pi(w)" means of the weight policy.

=================  ===========================================================
``eta_w``          temperature ``eta`` (REPS) or ``eta_1`` (Adapter) of pi(w)
``eta_a``          temperature ``eta_2`` of lambda(a)
``kl_step``        Gaussian ``KL(pi_new(w) || pi_old(w))``
``kl_step_sample`` sample estimate of the same KL from the sample weights
                   (:func:`mpadapt.reps.sample_kl`; equals epsilon when the bound is active)
``kl_target``      ``KL(pi_new(w) || pi_d)``
``ess``            effective sample size of the sample weights of pi(w)
``update``         how pi(w) was updated: ``ok``, ``symmetrised``, ``jitter``
                   or ``refused`` (:func:`mpadapt.reps.weighted_update`)
=================  ===========================================================

A method may return more keys (REPS ``active``, the Adapter's ``kl_step_a`` and the other
:data:`mpadapt.reps.ADAPTER_INFO_KEYS`, CMA-ES ``sigma``) for callers that drive it
themselves.  The run has a fixed budget (``n_iterations``), so there is no ``stop``; the
result is the current policy.
"""

from __future__ import annotations

import inspect
from dataclasses import dataclass
from typing import Any, ClassVar

import numpy as np

__all__ = ["Method", "MethodSpec", "INFO_KEYS", "RUN_KEYS", "ROLLOUT_KEYS", "method_spec"]

#: Keys of ``info`` that the metrics table keeps (module docstring).
INFO_KEYS = ("eta_w", "eta_a", "kl_step", "kl_step_sample", "kl_target", "ess", "update")

#: Top-level config keys that only the methods that read them hold in their run identity.
RUN_KEYS = ("gamma", "epsilon_w", "epsilon_a", "delta", "n_samples", "n_iterations")

#: The run keys that every method with rollouts reads (the runner's loop).
ROLLOUT_KEYS = ("n_samples", "n_iterations")


class Method:
    """Base class of the optimisers the runner drives; the protocol is the module docstring.

    Subclasses set :attr:`rollouts`, build from a task in :meth:`from_task` (or a constructor
    whose first argument is the task), keep ``policy`` (and ``policy_a``) current, and implement
    ``ask`` and ``tell``, or ``solve`` when ``rollouts`` is False.
    """

    #: True: the runner calls ask/tell ``n_iterations`` times; False: it calls solve once.
    rollouts: ClassVar[bool] = True
    #: lambda(a), or None for a method that samples ``w`` alone.
    policy_a = None

    @classmethod
    def from_task(cls, task, **keys: Any) -> Method:
        """Build the method for ``task``; ``keys`` are its run keys and ``algorithm.*`` keys (module docstring).

        The default is the constructor, ``cls(task, **keys)``.
        """
        return cls(task, **keys)

    def ask(self, n: int, rng: np.random.Generator):
        """``n`` samples to evaluate: ``w`` (m, dim_w), or ``(w, a)`` when ``policy_a`` is not None."""
        raise NotImplementedError(f"{type(self).__name__} asks for no rollouts (rollouts = False)")

    def tell(self, *rows_and_rewards) -> dict[str, Any]:
        """Update from the rows of the last :meth:`ask` and their rewards; return ``info``."""
        raise NotImplementedError(f"{type(self).__name__} asks for no rollouts (rollouts = False)")

    def solve(self, rng: np.random.Generator) -> dict[str, Any]:
        """Rollout-free methods: compute the policy once; return ``info``."""
        raise NotImplementedError(f"{type(self).__name__} asks for rollouts (rollouts = True): call ask and tell")


@dataclass(frozen=True)
class MethodSpec:
    """What the runner and the config checks know of a method, read from its class by :func:`method_spec`.

    Attributes
    ----------
    name : str
        ``algorithm.name``.
    cls : type
        The :class:`Method` subclass.
    takes : tuple of str
        The run keys :meth:`Method.from_task` takes (in :data:`RUN_KEYS` order).
    reads : tuple of str
        The run keys in the method's run identity: ``takes`` plus :data:`ROLLOUT_KEYS` with rollouts.
    options : dict of str -> default
        The ``algorithm.*`` keys and their defaults, in signature order.
    """

    name: str
    cls: type
    takes: tuple
    reads: tuple
    options: dict

    @property
    def rollouts(self) -> bool:
        """bool: whether the method asks for rollouts (:attr:`Method.rollouts`)."""
        return bool(self.cls.rollouts)

    def ignores(self) -> tuple:
        """tuple of str: the run keys the method does not read (left out of its run identity; ``epsilon``, their
        shorthand, is never part of one)."""
        return tuple(k for k in RUN_KEYS if k not in self.reads)

    def describe_reads(self) -> str:
        """str: ``"algorithm=cmaes reads gamma, n_samples, n_iterations of the top-level keys, not ..."``."""
        ignored = self.ignores()
        if "epsilon_w" in ignored and "epsilon_a" in ignored:  # and their shorthand
            ignored = tuple(k for key in ignored for k in (("epsilon", key) if key == "epsilon_w" else (key,)))
        text = f"algorithm={self.name} reads {', '.join(self.reads) or 'none'} of the top-level keys"
        return text + (f", not {', '.join(ignored)}" if ignored else "")


def method_spec(name: str, cls: type, where: str | None = None) -> MethodSpec:
    """Read a method's run keys and ``algorithm.*`` keys from its :meth:`Method.from_task` (or constructor).

    Parameters
    ----------
    name : str
        ``algorithm.name``.
    cls : type
        A :class:`Method` subclass.
    where : str, optional
        How the method was found (``algorithm.target=...``), for the errors.

    Raises
    ------
    ValueError
        If ``cls`` is not a :class:`Method` subclass, or its signature does not follow the protocol: the
        first parameter is not ``task``, it takes ``*args`` or ``**kwargs``, or an ``algorithm.*`` key
        has no default.
    """
    where = where or f"algorithm={name}"
    if not (isinstance(cls, type) and issubclass(cls, Method)):
        raise ValueError(f"{where}: {cls!r} is not a subclass of mpadapt.methods.Method")
    own = cls.__mro__[: cls.__mro__.index(Method)]
    factory = cls.from_task if any("from_task" in vars(k) for k in own) else cls
    params = list(inspect.signature(factory).parameters.values())
    if not params or params[0].name != "task":
        raise ValueError(f"{where}: {cls.__name__}'s first argument must be the task, "
                         f"got ({', '.join(p.name for p in params)})")
    takes, options = [], {}
    for p in params[1:]:
        if p.kind in (p.VAR_POSITIONAL, p.VAR_KEYWORD):
            raise ValueError(f"{where}: {cls.__name__} takes {p}; name its algorithm.* keys instead")
        if p.name in RUN_KEYS:
            takes.append(p.name)
        elif p.default is inspect.Parameter.empty:
            raise ValueError(f"{where}: algorithm.{p.name} has no default; give it one in {cls.__name__}")
        else:
            options[p.name] = p.default
    reads = set(takes) | (set(ROLLOUT_KEYS) if cls.rollouts else set())
    return MethodSpec(name, cls, tuple(k for k in RUN_KEYS if k in takes), tuple(k for k in RUN_KEYS if k in reads),
                      options)
