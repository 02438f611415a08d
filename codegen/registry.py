"""Which estimators are generated to C: one :class:`EstimatorCodegen` entry each.

Adding an estimator to the generated code is one entry in :data:`ESTIMATORS`: a short name (the
file infix, ``slip_<model>_<name>_d.c``), the builder (``"module:function"``, called with a
:class:`slipest.models.Model`, returning the estimator's CasADi Function(s)), and the names of the
functions it returns (the C names ``slip_<model>_<function>_d`` and the descriptor's slots). Nothing
else in codegen/ knows about a particular estimator.
"""

from __future__ import annotations

import dataclasses
import importlib
from typing import Callable, Mapping

import casadi as ca


@dataclasses.dataclass(frozen=True)
class EstimatorCodegen:
    #: Short name: file infix and C name part (``slip_<model>_<name>_d.c``).
    name: str
    #: ``"module:function"``: function(model) -> a Function, a sequence of Functions (in the order of
    #: ``functions``) or a dict ``{function name: Function}``.
    builder: str
    #: Names of the generated functions (C ``slip_<model>_<function>_<d|f>``, descriptor slot names).
    functions: tuple[str, ...]
    #: One line for the file banners and the descriptor header.
    summary: str
    #: Extra casadi.CodeGenerator options for this estimator (e.g. ``{"avoid_stack": True}``).
    options: Mapping[str, object] = dataclasses.field(default_factory=dict)
    #: Optional ``"module:function"``: function(model) -> {MACRO_SUFFIX: int or float}, emitted as
    #: ``SLIP_<MODEL>_<NAME>_<MACRO_SUFFIX>`` in the model header (e.g. a window length).
    constants: str | None = None

    def build(self, model) -> dict[str, ca.Function]:
        """The estimator's Functions for ``model``, by function name, in ``functions`` order."""
        got = _resolve(self.builder)(model)
        if isinstance(got, ca.Function):
            got = [got]
        if isinstance(got, Mapping):
            missing = [n for n in self.functions if n not in got]
            if missing:
                raise ValueError(f"{self.builder} returned no function {', '.join(missing)}")
            return {n: got[n] for n in self.functions}
        got = list(got)
        if len(got) != len(self.functions):
            raise ValueError(f"{self.builder} returned {len(got)} functions, the registry expects "
                             f"{len(self.functions)} ({', '.join(self.functions)})")
        return dict(zip(self.functions, got))

    def macro_constants(self, model) -> dict[str, float]:
        return dict(_resolve(self.constants)(model)) if self.constants else {}


def _resolve(path: str) -> Callable:
    module, _, attr = path.partition(":")
    obj = importlib.import_module(module)
    for part in attr.split("."):
        obj = getattr(obj, part)
    return obj


ESTIMATORS: tuple[EstimatorCodegen, ...] = (
    EstimatorCodegen(
        name="ekf",
        builder="slipest.models.ekf:ekf_step_function",
        functions=("ekf_step",),
        summary="EKF step, slipest.models.ekf.ekf_step_function: "
                "(x, P, u, z, mask, dt, q, r) -> (x_next, P_next, innovation, nis, observable, min_pivot)",
    ),
    EstimatorCodegen(
        name="ukf",
        builder="slipest.models.ukf:ukf_step_function",
        functions=("ukf_step",),
        summary="UKF step (scaled UT, default alpha/beta/kappa), slipest.models.ukf.ukf_step_function: "
                "the EKF step's signature",
        constants="slipest.codegen.registry:ukf_constants",
    ),
)


def ukf_constants(model) -> dict[str, float]:
    """The sigma-point parameters baked into the generated UKF step (slipest.models.ukf defaults)."""
    from slipest.models import ukf

    return {"ALPHA": float(ukf.DEFAULT_ALPHA), "BETA": float(ukf.DEFAULT_BETA), "KAPPA": float(ukf.DEFAULT_KAPPA)}


def get_estimator(name: str) -> EstimatorCodegen:
    for e in ESTIMATORS:
        if e.name == name:
            return e
    raise ValueError(f"unknown estimator {name!r}; generated: {', '.join(e.name for e in ESTIMATORS)}")
