"""The vocabulary every codegen module shares: precisions, the descriptor types header's name and
version, a generation target, names of C macros, the file banner and the regenerate command.

Its own module so that the generator and the descriptor writer both import it, and neither imports
the other's internals.
"""

from __future__ import annotations

import dataclasses
import re

import casadi as ca

from slipest.models import Model

from . import ctext
from .registry import DEFAULT_ESTIMATORS, ESTIMATORS, mhe_window_option, smo_profile_option

#: Precision name -> (file/C-name suffix, C type).
PRECISIONS: dict[str, tuple[str, str]] = {"double": ("d", "double"), "float": ("f", "float")}
#: The model-agnostic header with the descriptor types (one per output folder).
TYPES_HEADER = "slip_model_types.h"
#: Version of the descriptor layout in slip_model_types.h (SLIP_MODEL_TYPES_VERSION).
TYPES_VERSION = 7
CASADI_INT = "int32_t"
DEFAULT_OUT = "generated"


@dataclasses.dataclass(frozen=True)
class Target:
    """One model to generate, and how the user named it (for the regenerate command). Its name is the
    model's (:attr:`slipest.models.Model.name`: a user's instance is named after its attribute)."""

    model: Model
    arg: str
    builtin: bool

    @property
    def name(self) -> str:
        return self.model.name

    @property
    def prefix(self) -> str:
        return f"slip_{self.model.name}"

    @property
    def macro(self) -> str:
        return f"SLIP_{self.model.name.upper()}"


@dataclasses.dataclass
class FunctionInfo:
    name: str          # slot name, e.g. "ekf_step"
    estimator: str
    name_in: list[str]
    name_out: list[str]
    numel_in: list[int]
    numel_out: list[int]
    sizes: dict[str, int]  # SZ_ARG, SZ_RES, SZ_IW, SZ_W of the generated C


# -- names -----------------------------------------------------------------------------------------
_IDENT = re.compile(r"[A-Za-z_][A-Za-z0-9_]*")


def macro_name(name: str) -> str:
    m = re.sub(r"[^0-9A-Za-z_]", "_", name).upper()
    return "_" + m if m[:1].isdigit() else m


def _index_macros(prefix: str, kind: str, names) -> list[str]:
    macros = [macro_name(n) for n in names]
    dup = {m for m in macros if macros.count(m) > 1}
    if dup:
        raise ValueError(f"{kind} names {sorted(n for n in names if macro_name(n) in dup)} give the same C "
                         f"macro once upper-cased; rename them")
    return [f"#define {prefix}_{kind}_{m} {i}" for i, m in enumerate(macros)]


def estimators_option(estimators) -> str:
    """The ``--estimators`` option that selects ``estimators`` ("" for the default set)."""
    names = [e.name for e in estimators]
    if names == [e.name for e in DEFAULT_ESTIMATORS]:
        return ""
    return " --estimators " + ("all" if names == [e.name for e in ESTIMATORS] else ",".join(names))


def regenerate_command(target: Target, precisions: tuple[str, ...], out: str | None = None,
                       estimators=DEFAULT_ESTIMATORS) -> str:
    cmd = f"slipest codegen --model {target.arg}" + estimators_option(estimators) + mhe_window_option(estimators) \
        + smo_profile_option(estimators)
    if tuple(precisions) != tuple(PRECISIONS):
        cmd += f" --precision {precisions[0]}"
    if out is not None:
        cmd += f" --out {out}"
    elif not target.builtin:
        cmd += " --out DIR"
    return cmd


#: Banner line of the estimator units: what ctext.drop_null_checks requires of a caller.
CALLING_NOTE = ("calling:    every arg[i] and res[i] pointer must be non-NULL (CasADi's per-element NULL "
                "checks are removed)")


def banner(target: Target | None, what: str, precision: str | None, precisions: tuple[str, ...],
           estimators=DEFAULT_ESTIMATORS, extra: tuple[str, ...] = (),
           agnostic: str = "model-agnostic descriptor types") -> str:
    lines = ["slipest generated code: DO NOT EDIT (regenerate instead; edits are lost).", ""]
    if target is None:
        lines += [f"model:      none ({agnostic}, the same for every model)"]
    else:
        m = target.model
        spec = m.spec
        # names and units only: the values are run-time inputs, so this file serves every vehicle
        params = ", ".join(f"{n} [{u}]" if u else n for n, u in zip(m.param_names, m.param_units))
        if len(params) > 200:
            params = params[:197] + "..."
        lines += [f"model:      {target.name} ({type(spec).__module__}.{type(spec).__qualname__})",
                  f"parameters: {params + ' (run-time input p)' if params else '(none)'}",
                  f"spec hash:  {m.spec_hash} (structure)"]
    lines.append(f"estimator:  {what}")
    if precision is not None:
        lines.append(f"precision:  {precision} (casadi_real {PRECISIONS[precision][1]}, casadi_int {CASADI_INT})")
    lines.append(f"generator:  slipest.codegen, casadi {ca.__version__}")
    if target is None:
        lines.append("regenerate: slipest codegen --model all   (--out DIR for another folder)")
    else:
        cmd = regenerate_command(target, precisions, estimators=estimators)
        lines.append(f"regenerate: {cmd}" + ("   (--out DIR for another folder than generated/)"
                                             if target.builtin else "   (DIR: the folder of this file)"))
    lines += list(extra)
    return ctext.comment_block(lines)
