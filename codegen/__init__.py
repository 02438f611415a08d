"""slipest.codegen: the estimators' CasADi Functions as C99 in generated/ (``slipest codegen``).

Layout of an output folder (default ``generated/``, flat, every external name model-prefixed so
several models link into one program; ``M`` is the model name, e.g. ``skid_steer``):

``slip_model_types.h``
    model-agnostic descriptor types ``slip_model_d_t`` / ``slip_model_f_t`` and
    ``slip_function_d_t`` / ``_f_t`` (documented in the file), for runtime_c/.
``slip_M_model.h``
    macros: ``SLIP_M_NX/_NU/_NZ/_N_SLIP``, ``SLIP_M_STATE_<NAME>`` indices, initialisers of the slip
    index / angle masks / default tuning, per function ``SLIP_M_<FUNCTION>_SZ_ARG/_SZ_RES/_SZ_IW/_SZ_W``,
    ``_N_IN/_N_OUT``, ``_IN_<NAME>`` / ``_OUT_<NAME>`` indices and ``_NUMEL``; ``SLIP_M_SZ_*_MAX``;
    and ``extern const slip_model_d_t slip_M_model_d`` (and ``_f``).
``slip_M_model_d.c`` / ``slip_M_model_f.c``
    the const descriptor of each precision (names, indices, bounds, tuning, function table).
``slip_M_<est>_d.c/.h`` / ``slip_M_<est>_f.c/.h``
    one casadi.CodeGenerator unit per estimator and precision; the functions are C
    ``slip_M_<function>_d`` / ``_f`` (e.g. ``slip_skid_steer_ekf_step_f``), casadi's internal symbols
    prefixed ``slip_M_<est>_<d|f>_``.

A double build compiles ``*_d.c``, a float build ``*_f.c``. The estimators are listed in
:mod:`slipest.codegen.registry` (one entry each). Every file starts with a banner (model, class,
spec hash, estimator, precision, casadi version, the regenerate command, "DO NOT EDIT"); no
timestamps or paths, so a generation is byte-for-byte reproducible (tests/test_codegen.py checks
generated/ is current).
"""

from .command import run
from .generator import (PRECISIONS, TYPES_HEADER, Target, compare_files, generate_files, model_files,
                        resolve_models, write_files)
from .registry import ESTIMATORS, EstimatorCodegen

__all__ = ["run", "generate_files", "model_files", "resolve_models", "write_files", "compare_files",
           "Target", "PRECISIONS", "TYPES_HEADER", "ESTIMATORS", "EstimatorCodegen"]
