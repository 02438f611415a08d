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
    #: ``functions``) or a dict ``{function name: Function}``; or None when the estimator does not
    #: exist for that model (it is then left out of that model's files, its descriptor slots NULL).
    builder: str
    #: Names of the generated functions (C ``slip_<model>_<function>_<d|f>``, descriptor slot names).
    functions: tuple[str, ...]
    #: One line for the file banners and the descriptor header.
    summary: str
    #: Extra casadi.CodeGenerator options for this estimator (e.g. ``{"avoid_stack": True}``).
    options: Mapping[str, object] = dataclasses.field(default_factory=dict)
    #: Optional ``"module:function"``: function(model) -> {MACRO_SUFFIX: number or sequence}, emitted as
    #: ``SLIP_<MODEL>_<NAME>_<MACRO_SUFFIX>`` in the model header (a sequence as ``..._INIT {a, b}``),
    #: e.g. a window length or default gains.
    constants: str | None = None

    def build(self, model) -> dict[str, ca.Function] | None:
        """The estimator's Functions for ``model``, by function name, in ``functions`` order (None:
        no such estimator for this model)."""
        got = _resolve(self.builder)(model)
        if got is None:
            return None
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


#: The generated estimators. MHE is not here yet: models/mhe.py was being reworked (its iteration and
#: backtracking Functions changing) when this was written; its entry will be builder = a function
#: returning {"mhe_gn_iter": ..., "mhe_cost": ...} at the MHE runner's default N (see smo_functions).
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
    EstimatorCodegen(
        name="smo",
        builder="slipest.codegen.registry:smo_functions",
        functions=("smo_init", "smo_step"),
        summary="SMO init and step with the SMO runner's default options, slipest.models.smo.smo_functions: "
                "smo_init(x0, z0, m0) -> xo; smo_step(xo, u, z, mask, dt, gains, lpf) -> (xo_next, x, "
                "violation, observable, bound, bound_model, s, eq)",
        constants="slipest.codegen.registry:smo_constants",
    ),
)


def _defaults(cls) -> dict:
    """Default keyword values of a runner's __init__ (so the C follows the Python runner's defaults)."""
    import inspect

    return {k: p.default for k, p in inspect.signature(cls.__init__).parameters.items()
            if p.default is not inspect.Parameter.empty}


def ukf_constants(model) -> dict[str, float]:
    """The sigma-point parameters baked into the generated UKF step (slipest.models.ukf defaults)."""
    from slipest.models import ukf

    return {"ALPHA": float(ukf.DEFAULT_ALPHA), "BETA": float(ukf.DEFAULT_BETA), "KAPPA": float(ukf.DEFAULT_KAPPA)}


#: dt (s) for which the SMO's low-pass coefficients are emitted (SLIP_<MODEL>_SMO_LPF_INIT); the
#: filter is designed per dt (python-control), so a runtime at another rate needs other coefficients.
SMO_LPF_DT = 0.01


def _smo_options() -> dict:
    from slipest.models.smo import SMO

    d = _defaults(SMO)
    return {k: d[k] for k in ("order", "discretisation", "slip_angle_channel", "sin_min", "feedforward",
                              "on_stop", "min_charge")}


def smo_functions(model):
    """smo_init and smo_step as the SMO runner builds them by default (None: no SMO for this model)."""
    from slipest.models import smo

    if model.name not in smo.DEFAULT_GAINS:
        return None
    init, step, _layout, _eq = smo.smo_functions(model, **_smo_options())
    return {"smo_init": init, "smo_step": step}


def smo_constants(model) -> dict:
    from slipest.models import smo

    if model.name not in smo.DEFAULT_GAINS:
        return {}
    runner = smo.SMO(model)
    return {"GAINS_INIT": [float(v) for v in runner.gains_vector],
            "CUTOFF_HZ": float(runner.cutoff_hz), "LPF_ORDER": int(runner.order),
            "LPF_DT": SMO_LPF_DT, "LPF_INIT": [float(v) for v in runner.lpf_coefficients(SMO_LPF_DT)]}


def get_estimator(name: str) -> EstimatorCodegen:
    for e in ESTIMATORS:
        if e.name == name:
            return e
    raise ValueError(f"unknown estimator {name!r}; generated: {', '.join(e.name for e in ESTIMATORS)}")
