"""The model descriptor: ``slip_model_types.h`` (types, model-agnostic) and per model
``slip_<model>_model.h`` (macros, extern descriptors) and ``slip_<model>_model_<d|f>.c`` (one const
descriptor per precision). The layout is documented in the emitted slip_model_types.h."""

from __future__ import annotations

import numpy as np

from slipest.models import health, ranges
from slipest.models.estimator import DEFAULT_TUNING

from . import ctext
from .common import (CASADI_INT, PRECISIONS, TYPES_HEADER, TYPES_VERSION, FunctionInfo, Target, _index_macros,
                     banner, macro_name)
from .registry import ESTIMATORS

_TYPES_DOC = """\
Descriptor of a generated model, for the model-agnostic runtime (runtime_c/).

Every generated folder holds this header and, per model M (e.g. skid_steer):

  slip_M_model.h             dimension, index and work-size macros (SLIP_M_NX, SLIP_M_EKF_STEP_SZ_W ...),
                             extern const slip_model_d_t slip_M_model_d / slip_model_f_t slip_M_model_f
  slip_M_model_d.c, _f.c     the descriptor of the double / float build
  slip_M_<est>_d.c/.h, _f    the estimator's CasADi functions, C names slip_M_<function>_d / _f
  slip_math_f.h, slip_math_f.c   the float build's math (slip_sinf ...), called by the _f files

A double build compiles the *_d.c files, a float build the *_f.c files; several models link into
one program (every external name carries the model prefix). The two precisions use distinct types
(slip_model_d_t / slip_model_f_t) so both can be included together; a runtime built for one
precision can alias one of them (e.g. typedef slip_model_f_t slip_model_t).

Calling a function (CasADi's calling convention):
  const slip_function_d_t *fn = slip_skid_steer_model_d.ekf_step;   (NULL if not generated)
  const double *arg[SZ_ARG]; double *res[SZ_RES]; int32_t iw[SZ_IW]; double w[SZ_W];
  arg[i] = input i: fn->numel_in[i] values, dense, column-major (NULL reads as all zeros);
  res[i] = output i: fn->numel_out[i] values (NULL: not computed);
  fn->eval(arg, res, iw, w, 0) returns 0 on success.
  Size the arrays with the model's macros (SLIP_M_<FUNCTION>_SZ_ARG ... or SLIP_M_SZ_W_MAX ...) at
  compile time, or with fn->sz_arg ... at run time; arg and res need at least n_in / n_out entries.
  The generated code keeps no state and allocates nothing; mem is always 0.

Leaving an estimator out (flash, build time): compile with -DSLIPEST_WITH_<EST>=0 (e.g.
SLIPEST_WITH_MHE=0); its slots are then NULL,
it is not in functions[], and its slip_M_<est>_<d|f>.c need not be compiled or linked.

Estimator defaults: model->smo_defaults / mhe_defaults point to the estimator's run-time defaults
(slip_smo_defaults_<d|f>_t ..., below), written from the options dataclasses of models/ (SMOOptions,
MHEOptions): the runtime takes them for every setting its config leaves 0 / NULL. NULL where the
estimator is not generated for the model or is left out.

The input and output order of each function is the Python Function's (models/<est>.py), e.g.
ekf_step: (x, L, u, z, mask, dt, q, r, p) -> (x_next, L_next, P_next, innovation, nis, observable, min_pivot)
(L: the lower Cholesky factor of the covariance P = L L^T);
name_in / name_out hold the names for a run-time check.

Model parameters (wheel radius, track width ...) are a run-time input of every function: its last
input "p", n_params values in the order of param_names (the Python ModelSpec's fields). The
generated functions therefore depend only on the model's structure, and spec_hash (the Python
Model.spec_hash) names that structure: every place where C and Python meet compares it.
param_default holds the values of the spec the code was generated from.
"""


def _struct(s: str, real: str) -> str:
    slots = []
    for est in ESTIMATORS:
        for fn in est.functions:
            slots.append(f"    const slip_function_{s}_t *{fn};  /**< {est.name}: {fn}, NULL if not generated */")
    slot_text = "\n".join(slots + _defaults_members(s)
                          + [f"    const slip_health_defaults_{s}_t *health_defaults;  /**< gate and divergence test "
                             f"defaults (slipest.models.health) */"])
    return _defaults_types(s, real) + _health_type(s, real) + f"""\
/** Calling convention of a generated function, {real} build. */
typedef int (*slip_eval_{s}_fn)(const {real} **arg, {real} **res, {CASADI_INT} *iw, {real} *w, int mem);

/** One generated CasADi function, {real} build. */
typedef struct slip_function_{s} {{
    const char *name;                /**< function name, e.g. "ekf_step" */
    const char *estimator;           /**< estimator it belongs to, e.g. "ekf" */
    const char *c_name;              /**< C symbol of eval, e.g. "slip_skid_steer_ekf_step_{s}" */
    slip_eval_{s}_fn eval;             /**< the function */
    {CASADI_INT} n_in, n_out;              /**< number of inputs / outputs */
    const char *const *name_in;      /**< n_in input names */
    const char *const *name_out;     /**< n_out output names */
    const {CASADI_INT} *numel_in;         /**< n_in: values of each input (dense, column-major) */
    const {CASADI_INT} *numel_out;        /**< n_out: values of each output (dense, column-major) */
    {CASADI_INT} sz_arg, sz_res;          /**< entries of the arg / res pointer arrays */
    {CASADI_INT} sz_iw, sz_w;             /**< elements of the integer / real work arrays */
}} slip_function_{s}_t;

/** A generated model, {real} build. Arrays are const and live as long as the program. */
typedef struct slip_model_{s} {{
    const char *name;                /**< model name, e.g. "skid_steer" */
    const char *spec_hash;           /**< slipest Model.spec_hash of the specification */
    const char *casadi_version;      /**< casadi version that generated the functions */
    {CASADI_INT} nx, nu, nz;               /**< numbers of states, inputs, measurements */
    const char *const *state_names;        /**< nx */
    const char *const *input_names;        /**< nu */
    const char *const *measurement_names;  /**< nz */
    {CASADI_INT} n_params;                /**< number of model parameters: the input "p" of every function */
    const char *const *param_names;        /**< n_params, the ModelSpec's fields in declaration order */
    const char *const *param_units;        /**< n_params, e.g. "m" ("" where the spec declares none) */
    const {real} *param_default;        /**< n_params: the parameters of the spec the code was generated from */
    {CASADI_INT} n_slip;                  /**< number of slip states */
    const {CASADI_INT} *slip_index;       /**< n_slip: state index of each slip state */
    const uint8_t *angle_state_mask;       /**< nx: 1 for an angle state (wrapped to (-pi, pi]) */
    const uint8_t *angle_measurement_mask; /**< nz: 1 for an angle measurement */
    const {CASADI_INT} *translation_measurement; /**< nx: measurement reading this state as a plain translation
                                           (Model.translation_measurement), -1 if none */
    const {real} *state_lower;          /**< nx: lower bound per state (slip bounds; -HUGE_VAL(F) elsewhere) */
    const {real} *state_upper;          /**< nx: upper bound per state (HUGE_VAL(F) elsewhere) */
    /* physical ranges of the inputs (slipest.models.ranges): outside, SLIP_ERR_RANGE and nothing changes */
    const {real} *input_lower;          /**< nu: lowest value of each input */
    const {real} *input_upper;          /**< nu: highest value of each input */
    const {real} *measurement_lower;    /**< nz: lowest value of each measurement (the range of the state it reads) */
    const {real} *measurement_upper;    /**< nz: highest value of each measurement */
    const {real} *state_range_lower;    /**< nx: lowest value of each state in x0 (the slip bounds for the slips) */
    const {real} *state_range_upper;    /**< nx: highest value of each state in x0 */
    const {real} *param_lower;          /**< n_params: lowest value of each model parameter */
    const {real} *param_upper;          /**< n_params: highest value of each model parameter */
    {CASADI_INT} course_state;           /**< heading state initialised from a ground velocity's course where no
                                           measurement gives it (Model.course_heading), -1 if none */
    {CASADI_INT} course_east, course_north; /**< the measurements of that ground velocity (east, north) */
    {real} course_min_speed;            /**< slowest ground velocity whose course is used (ranges.COURSE_MIN_SPEED) */
    {real} dt_max;                      /**< largest step (s): dt in (0, dt_max] */
    {real} variance_min;                /**< smallest r and P0 diagonal entry */
    {real} variance_max;                /**< largest q, r and P0 diagonal entry */
    int has_default_tuning;          /**< 1 if q, r and p0 below are set, 0 (NULLs) if the model has none */
    const {real} *q;                    /**< nx: process noise intensity, Q = diag(q) dt */
    const {real} *r;                    /**< nz: measurement noise variance, R = diag(r) */
    const {real} *p0;                   /**< nx*nx, column-major: initial covariance */
    {CASADI_INT} n_functions;             /**< number of generated functions */
    const slip_function_{s}_t *functions; /**< all of them, in estimator registry order */
{slot_text}
}} slip_model_{s}_t;
"""


def _health_type(s: str, real: str) -> str:
    """The gate and divergence defaults of a model (slipest.models.health.HealthOptions and the model's
    measurement groups), shared by the EKF, UKF and MHE."""
    return f"""\
/** Gate and divergence-test defaults (slipest.models.health.HealthOptions; the model's measurement groups). */
typedef struct slip_health_defaults_{s} {{
    {real} gate_probability;  /**< probability inside a group's chi-square gate (1: no gate) */
    {CASADI_INT} reopen_after;  /**< consecutive rejections of a group after which it is accepted until it passes */
    {CASADI_INT} divergence_window;  /**< measured steps in the divergence test's window */
    {real} divergence_probability;  /**< probability of the window's chi-square test (1: no test) */
    {real} start_reopen_s;  /**< s: held stretch after which a start re-opens a slip's covariance (inf: never) */
    {CASADI_INT} n_groups;  /**< measurement groups (Model.measurement_groups) */
    const {CASADI_INT} *group;  /**< nz: the group of each measurement */
    /* The quantiles of the default probabilities above (slipest.models.health.gate_thresholds,
     * divergence_constants): the runtime takes them when its probabilities are these, and needs no
     * quantile code then (SLIPEST_HEALTH_ANY_PROBABILITY=OFF) */
    {CASADI_INT} n_gate_threshold;  /**< entries of gate_threshold: the largest group's size */
    const {real} *gate_threshold;  /**< gate of a group with k = 1..n_gate_threshold present channels (at index k - 1) */
    {real} divergence_z;  /**< normal quantile of divergence_probability */
    {real} divergence_z1;  /**< normal quantile of (1 + divergence_probability) / 2 */
    {real} divergence_chi2_2;  /**< chi-square quantile of divergence_probability with 2 degrees of freedom */
}} slip_health_defaults_{s}_t;

"""


def types_header() -> str:
    head = banner(None, "all (descriptor types: " + ", ".join(e.name for e in ESTIMATORS) + ")", None, ())
    body = "\n".join(_struct(PRECISIONS[p][0], PRECISIONS[p][1]) for p in PRECISIONS)
    return (head + ctext.comment_block(_TYPES_DOC.splitlines())
            + "#ifndef SLIP_MODEL_TYPES_H\n#define SLIP_MODEL_TYPES_H\n\n#include <stdint.h>\n\n"
            + "#ifdef __cplusplus\nextern \"C\" {\n#endif\n\n"
            + f"/** Layout version of the structs below. */\n#define SLIP_MODEL_TYPES_VERSION {TYPES_VERSION}\n\n"
            + "/** Largest divergence window of the gate's health test (slipest.models.health.WINDOW_MAX). */\n"
            + f"#define SLIP_HEALTH_WINDOW_MAX {health.WINDOW_MAX}\n\n"
            + body
            + "\n#ifdef __cplusplus\n} /* extern \"C\" */\n#endif\n\n#endif /* SLIP_MODEL_TYPES_H */\n")


def _tuning(model):
    t = DEFAULT_TUNING.get(model.spec.name)
    if t is None:
        return None
    t.check(model)
    return t.q, t.r, t.p0


def _constant(v) -> str:
    if isinstance(v, (list, tuple, np.ndarray)):
        return _init(list(np.asarray(v, dtype=float).reshape(-1)), ctext.c_double)
    if isinstance(v, (bool, np.bool_)):
        return str(int(v))
    if isinstance(v, (int, np.integer)):
        return str(int(v))
    return ctext.c_double(float(v))


def _init(values, fmt) -> str:
    return "{" + ", ".join(fmt(v) for v in values) + "}"


def model_descriptor(target: Target, precisions, estimators, infos: list[FunctionInfo],
                     constants: dict[str, float], selected=None) -> dict[str, str]:
    """``estimators``: the ones generated for this model; ``selected``: the ones asked for (for the
    regenerate command in the banners)."""
    selected = estimators if selected is None else selected
    m = target.model
    P = target.macro
    est_names = ", ".join(e.name for e in estimators)
    files = {}
    tuning = _tuning(m)
    lo, hi = m.slip_bounds()
    slip_index = [int(i) for i in m.slip_index]
    ang_x = [int(b) for b in m.angle_state_mask]
    ang_z = [int(b) for b in m.angle_measurement_mask]
    trans = [int(j) for j in m.translation_measurement]
    defaults = "defaults:   " + (", ".join(f"{n}={v!r}" for n, v in zip(m.param_names, m.p.tolist())) or "(none)")

    # -- header -------------------------------------------------------------------------------
    guard = f"{P}_MODEL_H"
    h = [banner(target, f"descriptor of {est_names}", None, precisions, selected, extra=(defaults,)),
         f"#ifndef {guard}\n#define {guard}\n\n#include \"{TYPES_HEADER}\"\n\n"
         "#ifdef __cplusplus\nextern \"C\" {\n#endif\n",
         f"/* Model {m.name}: dimensions and spec hash */",
         f"#define {P}_NX {m.nx}", f"#define {P}_NU {m.nu}", f"#define {P}_NZ {m.nz}",
         f"#define {P}_N_SLIP {len(slip_index)}",
         f"#define {P}_NP {m.n_p}",
         "/* 1 if slip_initial_state's heading-from-course rule applies (Model.course_heading) */",
         f"#define {P}_HAS_COURSE_HEADING {int(m.course_index[0] >= 0)}",
         f"#define {P}_SPEC_HASH \"{m.spec_hash}\"",
         f"#define {P}_HAS_DEFAULT_TUNING {0 if tuning is None else 1}",
         "", "/* Index of each state, input and measurement */"]
    h += _index_macros(P, "STATE", m.states)
    h += _index_macros(P, "INPUT", m.inputs)
    h += _index_macros(P, "MEAS", m.measurements)
    h += _index_macros(P, "PARAM", m.param_names)
    h += ["", "/* Initialisers for arrays (braced lists) */",
          f"#define {P}_SLIP_INDEX_INIT {_init(slip_index, str)}",
          f"#define {P}_ANGLE_STATE_MASK_INIT {_init(ang_x, str)}",
          f"#define {P}_ANGLE_MEAS_MASK_INIT {_init(ang_z, str)}",
          f"#define {P}_TRANSLATION_MEAS_INIT {_init(trans, str)}",
          "/* Parameters of the spec the code was generated from (the descriptor's param_default) */",
          f"#define {P}_DEFAULT_PARAMS_INIT {_init(m.p.tolist() or [0.0], ctext.c_double)}"]
    if tuning is not None:
        q, r, p0 = tuning
        h += [f"/* Default tuning (slipest.models.estimator.DEFAULT_TUNING[\"{m.name}\"]): Q = diag(q) dt, "
              "R = diag(r), P0 column-major */",
              f"#define {P}_DEFAULT_Q_INIT {_init(q, ctext.c_double)}",
              f"#define {P}_DEFAULT_R_INIT {_init(r, ctext.c_double)}",
              f"#define {P}_DEFAULT_P0_INIT {_init(np.asarray(p0).reshape(-1, order='F'), ctext.c_double)}"]
    if constants:
        h += ["", "/* Estimator constants */"]
        h += [f"#define {P}_{k} {_constant(v)}" for k, v in sorted(constants.items())]
    for info in infos:
        F = f"{P}_{macro_name(info.name)}"
        h += ["", f"/* {info.name} ({info.estimator}): C {target.prefix}_{info.name}_d / _f; work sizes of the "
                  f"generated C */",
              f"#define {F}_N_IN {len(info.name_in)}", f"#define {F}_N_OUT {len(info.name_out)}"]
        h += [f"#define {F}_{k} {v}" for k, v in info.sizes.items()]
        for kind, names, numels in (("IN", info.name_in, info.numel_in), ("OUT", info.name_out, info.numel_out)):
            macros = [macro_name(n) for n in names]
            if len(set(macros)) != len(macros):
                h.append(f"/* ({kind.lower()}put names collide once upper-cased: use name_{kind.lower()}) */")
                continue
            for i, (mac, n) in enumerate(zip(macros, numels)):
                h += [f"#define {F}_{kind}_{mac} {i}", f"#define {F}_{kind}_{mac}_NUMEL {n}"]
    h += ["", "/* Largest work sizes over this model's functions */"]
    for k in ("SZ_ARG", "SZ_RES", "SZ_IW", "SZ_W"):
        h.append(f"#define {P}_{k}_MAX {max([i.sizes[k] for i in infos], default=0)}")
    h += ["", "/* Estimators in the descriptors (all models): SLIPEST_WITH_<EST> 0 (e.g. -DSLIPEST_WITH_MHE=0)",
          " * leaves that estimator out (its slots NULL, not in functions[]); its slip_<model>_<est>_<d|f>.c",
          " * need not be compiled or linked then. Default 1. */"]
    for est in estimators:
        W = f"SLIPEST_WITH_{macro_name(est.name)}"
        h += [f"#ifndef {W}", f"#define {W} 1", "#endif"]
    h.append("")
    for precision in precisions:
        s = PRECISIONS[precision][0]
        h.append(f"/** Descriptor of {m.name}, {precision} build (slip_{m.name}_model_{s}.c). */")
        h.append(f"extern const slip_model_{s}_t {target.prefix}_model_{s};")
    h.append("\n#ifdef __cplusplus\n} /* extern \"C\" */\n#endif\n\n#endif /* " + guard + " */")
    files[f"{target.prefix}_model.h"] = "\n".join(h) + "\n"

    # -- one source per precision ---------------------------------------------------------------
    for precision in precisions:
        s, real = PRECISIONS[precision]
        lit = ctext.c_double if precision == "double" else ctext.c_float
        v = f"{target.prefix}_{s}"  # prefix of file-local names (safe in unity builds too)
        c = [banner(target, f"descriptor of {est_names}", precision, precisions, selected, extra=(defaults,)),
             "#include <math.h>\n#include <stddef.h>\n",
             f"#include \"{target.prefix}_model.h\""]
        for e in estimators:
            c += [f"#if SLIPEST_WITH_{macro_name(e.name)}", f"#include \"{target.prefix}_{e.name}_{s}.h\"", "#endif"]
        c.append("")

        def names(var, items):
            return f"static const char *const {v}_{var}[{max(len(items), 1)}] = " \
                   f"{_init(items, ctext.c_string) if items else '{NULL}'};"

        def ints(ctype, var, items):
            return f"static const {ctype} {v}_{var}[{max(len(items), 1)}] = {_init(items or [0], str)};"

        def reals(var, items):
            return f"static const {real} {v}_{var}[{max(len(items), 1)}] = {_init(list(items) or [0.0], lit)};"

        c += [names("state_names", m.states), names("input_names", m.inputs),
              names("measurement_names", m.measurements),
              names("param_names", m.param_names), names("param_units", m.param_units),
              reals("param_default", m.p),
              ints(CASADI_INT, "slip_index", slip_index),
              ints("uint8_t", "angle_state_mask", ang_x), ints("uint8_t", "angle_measurement_mask", ang_z),
              ints(CASADI_INT, "translation_measurement", trans),
              reals("state_lower", lo), reals("state_upper", hi),
              reals("input_lower", m.input_range[0]), reals("input_upper", m.input_range[1]),
              reals("measurement_lower", m.measurement_range[0]), reals("measurement_upper", m.measurement_range[1]),
              reals("state_range_lower", m.state_range[0]), reals("state_range_upper", m.state_range[1]),
              reals("param_lower", [a for a, _ in m.param_range]), reals("param_upper", [b for _, b in m.param_range])]
        if tuning is not None:
            q, r, p0 = tuning
            c += [reals("q", q), reals("r", r), reals("p0", np.asarray(p0).reshape(-1, order="F"))]
        c.append("")
        with_of = {info.name: f"SLIPEST_WITH_{macro_name(info.estimator)}" for info in infos}
        entries, index = [], []
        for info in infos:
            fv = f"{v}_{info.name}"
            c += [f"#if {with_of[info.name]}",
                  f"static const char *const {fv}_name_in[{len(info.name_in)}] = {_init(info.name_in, ctext.c_string)};",
                  f"static const char *const {fv}_name_out[{len(info.name_out)}] = "
                  f"{_init(info.name_out, ctext.c_string)};",
                  f"static const {CASADI_INT} {fv}_numel_in[{len(info.numel_in)}] = {_init(info.numel_in, str)};",
                  f"static const {CASADI_INT} {fv}_numel_out[{len(info.numel_out)}] = {_init(info.numel_out, str)};",
                  "#endif"]
            cname = f"{target.prefix}_{info.name}_{s}"
            sz = info.sizes
            entries += [f"#if {with_of[info.name]}",
                        f"    {{{ctext.c_string(info.name)}, {ctext.c_string(info.estimator)}, {ctext.c_string(cname)}, "
                        f"{cname},\n     {len(info.name_in)}, {len(info.name_out)}, {fv}_name_in, {fv}_name_out, "
                        f"{fv}_numel_in, {fv}_numel_out,\n     {sz['SZ_ARG']}, {sz['SZ_RES']}, {sz['SZ_IW']}, "
                        f"{sz['SZ_W']}}},",
                        "#endif"]
            index += [f"#if {with_of[info.name]}", f"    {v}_index_{info.name},", "#endif"]
        c.append("")
        c.append(f"/* Position of each function in {v}_functions (with the estimators left in) */")
        c.append(f"enum {v}_function_index {{\n" + "\n".join(index) + f"\n    {v}_n_functions\n}};\n")
        c.append("/* The functions, then a zero entry (so the array is never empty) */")
        c.append(f"static const slip_function_{s}_t {v}_functions[{v}_n_functions + 1] = {{\n"
                 + "\n".join(entries) + "\n    {0}\n};\n")
        fields = [f"    .name = {ctext.c_string(m.name)},",
                  f"    .spec_hash = {P}_SPEC_HASH,",
                  f"    .casadi_version = {ctext.c_string(_casadi_version())},",
                  f"    .nx = {P}_NX, .nu = {P}_NU, .nz = {P}_NZ,",
                  f"    .state_names = {v}_state_names,",
                  f"    .input_names = {v}_input_names,",
                  f"    .measurement_names = {v}_measurement_names,",
                  f"    .n_params = {P}_NP,",
                  f"    .param_names = {v}_param_names,",
                  f"    .param_units = {v}_param_units,",
                  f"    .param_default = {v}_param_default,",
                  f"    .n_slip = {P}_N_SLIP,",
                  f"    .slip_index = {v}_slip_index,",
                  f"    .angle_state_mask = {v}_angle_state_mask,",
                  f"    .angle_measurement_mask = {v}_angle_measurement_mask,",
                  f"    .translation_measurement = {v}_translation_measurement,",
                  f"    .state_lower = {v}_state_lower,",
                  f"    .state_upper = {v}_state_upper,",
                  f"    .input_lower = {v}_input_lower,",
                  f"    .input_upper = {v}_input_upper,",
                  f"    .measurement_lower = {v}_measurement_lower,",
                  f"    .measurement_upper = {v}_measurement_upper,",
                  f"    .state_range_lower = {v}_state_range_lower,",
                  f"    .state_range_upper = {v}_state_range_upper,",
                  f"    .param_lower = {v}_param_lower,",
                  f"    .param_upper = {v}_param_upper,",
                  f"    .course_state = {m.course_index[0]},",
                  f"    .course_east = {m.course_index[1]},",
                  f"    .course_north = {m.course_index[2]},",
                  f"    .course_min_speed = {lit(ranges.COURSE_MIN_SPEED)},",
                  f"    .dt_max = {lit(ranges.DT_MAX)},",
                  f"    .variance_min = {lit(ranges.VARIANCE_MIN)},",
                  f"    .variance_max = {lit(ranges.VARIANCE_MAX)},"]
        if tuning is not None:
            fields += ["    .has_default_tuning = 1,", f"    .q = {v}_q,", f"    .r = {v}_r,", f"    .p0 = {v}_p0,"]
        else:
            fields += ["    .has_default_tuning = 0,", "    .q = NULL,", "    .r = NULL,", "    .p0 = NULL,"]
        fields += [f"    .n_functions = {v}_n_functions,", f"    .functions = {v}_functions,"]
        c += _defaults_definitions(m, estimators, precision, v)
        for est in ESTIMATORS:
            for fn in est.functions:
                if fn in with_of:
                    fields += [f"#if {with_of[fn]}", f"    .{fn} = &{v}_functions[{v}_index_{fn}],", "#else",
                               f"    .{fn} = NULL,", "#endif"]
                else:
                    fields.append(f"    .{fn} = NULL,  /* not generated */")
        fields += _defaults_fields(estimators, v)
        ho = health.HealthOptions()
        largest = health.largest_group(m)
        gate = health.gate_thresholds(ho.gate_probability, largest)
        div = ", ".join(lit(x) for x in health.divergence_constants(ho.divergence_probability))
        c += [ints(CASADI_INT, "group", [int(g) for g in m.measurement_group]), reals("gate_threshold", gate),
              f"static const slip_health_defaults_{s}_t {v}_health_defaults = {{"
              f"{lit(ho.gate_probability)}, {ho.reopen_after}, {ho.divergence_window}, "
              f"{lit(ho.divergence_probability)}, {lit(ho.start_reopen_s)}, {len(m.measurement_groups)}, "
              f"{v}_group, {largest}, {v}_gate_threshold, {div}}};", ""]
        fields.append(f"    .health_defaults = &{v}_health_defaults,")
        c.append(f"const slip_model_{s}_t {target.prefix}_model_{s} = {{\n" + "\n".join(fields) + "\n};")
        files[f"{target.prefix}_model_{s}.c"] = "\n".join(c) + "\n"
    return files


# -- estimator defaults (registry EstimatorDefaults: the options dataclasses of models/) ----------------
def _defaults_ctype(kind: str, real: str) -> str:
    return {"int": CASADI_INT, "real": real, "string": "const char *", "reals": f"const {real} *",
            "strings": "const char *const *"}[kind]


def _defaults_types(s: str, real: str) -> str:
    """The typedefs of every registered estimator's defaults struct, {real} build."""
    out = []
    for est in ESTIMATORS:
        d = est.defaults
        if d is None:
            continue
        members = []
        for f in d.fields:
            doc = f.doc + (f" ({f.count} entries)" if f.count else "")
            ctype = _defaults_ctype(f.kind, real)
            members.append(f"    {ctype}{'' if ctype.endswith('*') else ' '}{f.name};  /**< {doc} */")
        out.append(f"/** {d.doc}, {real} build. */\ntypedef struct slip_{est.name}_defaults_{s} {{\n"
                   + "\n".join(members) + f"\n}} slip_{est.name}_defaults_{s}_t;\n\n")
    return "".join(out)


def _defaults_members(s: str) -> list[str]:
    """The model descriptor's pointers to the defaults (at the end of slip_model_<s>_t)."""
    return [f"    const slip_{e.name}_defaults_{s}_t *{e.name}_defaults;  /**< {e.name}: its defaults, NULL if not "
            f"generated */" for e in ESTIMATORS if e.defaults is not None]


def _defaults_value(kind: str, value, lit) -> str:
    if kind == "int":
        if isinstance(value, (float, np.floating)) and not float(value).is_integer():
            raise ValueError(f"defaults: {value!r} is not an integer")
        return str(int(value))
    if kind == "real":
        return lit(float(value))
    if kind == "string":
        return ctext.c_string(str(value))
    raise ValueError(f"defaults: no scalar of kind {kind!r}")


def _defaults_definitions(model, estimators, precision: str, v: str) -> list[str]:
    """The const defaults of the estimators generated for ``model`` (each inside its SLIPEST_WITH_<EST>)."""
    s, real = PRECISIONS[precision]
    lit = ctext.c_double if precision == "double" else ctext.c_float
    c = []
    for est in estimators:
        values = est.default_values(model, precision)
        if values is None:
            continue
        name = f"{v}_{est.name}_defaults"
        c.append(f"#if SLIPEST_WITH_{macro_name(est.name)}")
        init = []
        for f in est.defaults.fields:
            val = values[f.name]
            if f.kind in ("reals", "strings"):
                items = list(val)
                if len(items) != values[f.count]:
                    raise ValueError(f"{est.name} defaults: {f.name} has {len(items)} entries, {f.count} = "
                                     f"{values[f.count]}")
                ctype, fmt = ((f"const {real}", lit) if f.kind == "reals" else ("const char *const", ctext.c_string))
                c.append(f"static {ctype} {name}_{f.name}[{max(len(items), 1)}] = "
                         f"{_init(items, fmt) if items else '{0}'};")
                init.append(f"    .{f.name} = {name}_{f.name},")
            else:
                init.append(f"    .{f.name} = {_defaults_value(f.kind, val, lit)},")
        c.append(f"static const slip_{est.name}_defaults_{s}_t {name} = {{\n" + "\n".join(init) + "\n};")
        c.append("#endif")
    return c + ([""] if c else [])


def _defaults_fields(estimators, v: str) -> list[str]:
    """The descriptor initialiser's ``.<est>_defaults`` members (NULL where not generated or left out)."""
    generated = {e.name for e in estimators}
    fields = []
    for est in ESTIMATORS:
        if est.defaults is None:
            continue
        if est.name in generated:
            W = f"SLIPEST_WITH_{macro_name(est.name)}"
            fields += [f"#if {W}", f"    .{est.name}_defaults = &{v}_{est.name}_defaults,", "#else",
                       f"    .{est.name}_defaults = NULL,", "#endif"]
        else:
            fields.append(f"    .{est.name}_defaults = NULL,  /* not generated */")
    return fields


def _casadi_version() -> str:
    import casadi as ca

    return ca.__version__
