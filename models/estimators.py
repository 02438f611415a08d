"""The estimators by name: the one list of names and the one way to build a runner from a name.

    from slipest.models import estimators, get_model
    ekf = estimators.make("ekf", get_model("skid_steer"))            # the model's default tuning
    mhe = estimators.make("mhe", model, tuning, N=10)                 # options: the runner's keywords

The command line, codegen, the scripts and the tests take their names from :data:`NAMES`. A runner
class is imported on first use (the SMO's module imports python-control, over a second), so reading
the names costs nothing.
"""

from __future__ import annotations

import dataclasses
import importlib
import inspect

#: name -> "module:class" of its runner (relative to slipest.models), in the order reports list them.
#: Each runner's ``name`` attribute is its key here (tests/test_estimators.py checks it).
_RUNNERS = {
    "ekf": ".ekf:EKF",
    "ukf": ".ukf:UKF",
    "smo": ".smo:SMO",
    "mhe": ".mhe:MHE",
    "mhe_rti": ".mhe:MHERTI",
}

#: The estimators' names.
NAMES: tuple[str, ...] = tuple(_RUNNERS)


def runner(name: str) -> type:
    """The runner class of estimator ``name``; a one-line ValueError for an unknown name."""
    try:
        module, _, cls = _RUNNERS[name].partition(":")
    except (KeyError, TypeError):
        raise ValueError(f"unknown estimator {name!r}; known: {', '.join(NAMES)}") from None
    return getattr(importlib.import_module(module, __package__), cls)


def takes_tuning(name: str) -> bool:
    """Whether the estimator uses the shared noise :class:`~slipest.models.estimator.Tuning` (the SMO
    does not: its settings are its gains and filter)."""
    return "tuning" in inspect.signature(runner(name)).parameters


def make(name: str, model, tuning=None, **options):
    """A runner of estimator ``name`` for ``model``.

    ``tuning``: the noise settings (None: the model's default), given to the estimators that use
    one (:func:`takes_tuning`); the others are built without it. ``options``: keyword arguments of
    the runner (e.g. the SMO's ``gains``, the MHE's ``N``); an unknown one is a one-line ValueError
    naming the runner's options.
    """
    cls = runner(name)
    params = inspect.signature(cls).parameters
    known = [p.name for p in params.values() if p.kind is not p.VAR_KEYWORD and p.name not in ("model", "tuning")]
    options_class = getattr(cls, "options_class", None)  # SMOOptions, MHEOptions: its fields are keywords too
    if options_class is not None:
        known += [f.name for f in dataclasses.fields(options_class)]
    unknown = [k for k in options if k not in known]
    if unknown:
        raise ValueError(f"{name}: unknown option {', '.join(map(repr, unknown))}; its options: {', '.join(known)}")
    if "tuning" in params:
        return cls(model, tuning, **options)
    return cls(model, **options)


__all__ = ["NAMES", "runner", "takes_tuning", "make"]
