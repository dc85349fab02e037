"""The public API (mpadapt.__all__) is typed, documented and versioned."""

import inspect
import typing

import mpadapt
from mpadapt import tasks

PUBLIC = ("Gaussian", "RBFBasis", "fit_weights", "learn_demo_policy", "combine", "blend", "ActivationMap", "REPS",
          "Adapter")


def _callables():
    for name in PUBLIC:
        obj = getattr(mpadapt, name)
        if inspect.isclass(obj):
            yield f"{name}.__init__", obj.__init__
            for attr, member in vars(obj).items():
                if isinstance(member, property):
                    member = member.fget
                if inspect.isfunction(member) and not attr.startswith("_") or attr == "__call__":
                    yield f"{name}.{attr}", member
        else:
            yield name, obj
    yield "tasks.make", tasks.make


def test_public_api_has_type_hints_and_docstrings():
    for name, fn in _callables():
        hints = typing.get_type_hints(fn)  # resolves every annotation
        params = [p for p in inspect.signature(fn).parameters if p not in ("self", "cls")]
        assert "return" in hints, name
        missing = [p for p in params if p not in hints]
        assert not missing, (name, missing)
        assert inspect.getdoc(fn), name


def test_version_and_exports():
    assert isinstance(mpadapt.__version__, str) and mpadapt.__version__
    for name in PUBLIC:
        assert name in mpadapt.__all__


def test_the_lazy_package_exposes_every_name_and_submodule_and_nothing_else():
    """``mpadapt/__init__`` loads names on first use: every name of __all__ resolves to its module's object,
    submodules are attributes as in an eager package, an unknown name is an AttributeError."""
    import importlib

    import pytest

    assert set(mpadapt.__all__) == set(mpadapt._EXPORTS) | {"tasks"}
    for name in mpadapt.__all__:
        obj = getattr(mpadapt, name)
        if name != "tasks":
            assert obj is getattr(importlib.import_module(f"mpadapt.{mpadapt._EXPORTS[name]}"), name)
        assert name in dir(mpadapt)
    assert mpadapt.reps.GAMMA_MAX == 1e100 and mpadapt.gaussian.Gaussian is mpadapt.Gaussian
    with pytest.raises(AttributeError, match="module 'mpadapt' has no attribute 'nosuch'"):
        mpadapt.nosuch  # noqa: B018
