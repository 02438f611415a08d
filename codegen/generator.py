"""Generation of the C files of one or more models (see the package docstring for the layout).

:func:`generate_files` returns ``{file name: text}`` without touching the output folder;
:func:`write_files` and :func:`compare_files` apply or compare that set against a folder.
"""

from __future__ import annotations

import difflib
import importlib
import os
import re
import shutil
import sys
import tempfile
from pathlib import Path

import casadi as ca

from .files import new_temp_dir, recover_killed_runs
from slipest.models import MODELS, Model, ModelSpec

from . import ctext, descriptor
from .common import (_IDENT, CALLING_NOTE, CASADI_INT, PRECISIONS, TYPES_HEADER, FunctionInfo,
                     Target, banner, macro_name)
from .registry import DEFAULT_ESTIMATORS, EstimatorCodegen

#: Options of every casadi.CodeGenerator (per-estimator extras come from the registry).
CODEGEN_OPTIONS = {
    "with_header": True,      # the .h with the prototypes and the _SZ_ARG/_SZ_RES/_SZ_IW/_SZ_W macros
    "with_mem": False,        # no casadi/mem.h memory objects: the generated code has no state
    "with_export": False,     # no CASADI_SYMBOL_EXPORT (dllexport) decoration: linked statically
    "static_aux": True,       # casadi's helpers (casadi_sq, casadi_fmin...) static: no symbol clashes
    "cpp": False,
    "main": False,
    "mex": False,
    "verbose": False,
    "indent": 2,
    "casadi_int": CASADI_INT,  # DESIGN: casadi_int is a 32-bit int (stdint.h is included by us)
}


# -- resolving --model ---------------------------------------------------------------------------
def resolve_models(value: str) -> list[Target]:
    """``all``, a built-in model name, ``module.path:attr`` (a ModelSpec instance or class), or a
    comma list of these. Raises ValueError with a one-line message on a bad value."""
    targets: list[Target] = []
    for item in [v.strip() for v in value.split(",") if v.strip()]:
        if item == "all":
            targets += [Target(Model(cls()), name, True) for name, cls in MODELS.items()]
        elif ":" in item:
            targets.append(Target(_load_user_model(item), item, False))
        elif item in MODELS:
            targets.append(Target(Model(MODELS[item]()), item, True))
        else:
            raise ValueError(f"unknown model {item!r}; known: {', '.join(sorted(MODELS))}, all, "
                             f"or module.path:attr naming a ModelSpec")
    if not targets:
        raise ValueError("--model: give a model name, all, or module.path:attr")
    seen: dict[str, str] = {}
    out = []
    for t in targets:
        if t.name in seen:
            if seen[t.name] == t.arg:
                continue
            raise ValueError(f"two models named {t.name!r} ({seen[t.name]} and {t.arg}): the generated "
                             f"C names would clash")
        seen[t.name] = t.arg
        out.append(t)
    return out


def _load_user_model(item: str) -> Model:
    module_name, _, attr = item.partition(":")
    if not module_name or not attr:
        raise ValueError(f"--model {item!r}: expected module.path:attr")
    # Like `python -m`, look in the current folder too (a console script's sys.path lacks it).
    cwd = os.getcwd()
    added = cwd not in sys.path
    if added:
        sys.path.insert(0, cwd)
    try:
        module = importlib.import_module(module_name)
    except ImportError as e:
        raise ValueError(f"--model {item!r}: cannot import {module_name}: {e}") from None
    finally:
        if added:
            sys.path.remove(cwd)
    obj = module
    for part in attr.split("."):
        try:
            obj = getattr(obj, part)
        except AttributeError:
            raise ValueError(f"--model {item!r}: {module_name} has no attribute {attr}") from None
    if isinstance(obj, Model):
        return obj
    # an instance is named after the attribute that holds it (`tractor:tractor` -> slip_tractor_*),
    # a class after its declared name
    name = attr.split(".")[-1] if isinstance(obj, ModelSpec) else None
    if isinstance(obj, type) and issubclass(obj, ModelSpec):
        try:
            obj = obj()
        except TypeError as e:
            raise ValueError(f"--model {item!r}: cannot build {obj.__name__} with default parameters "
                             f"({e}); name an instance instead") from None
    if not isinstance(obj, ModelSpec):
        raise ValueError(f"--model {item!r}: expected a ModelSpec instance or class, got "
                         f"{type(obj).__name__}")
    try:
        return Model(obj, name=name)
    except Exception as e:  # a user's model: report it in one line
        raise ValueError(f"--model {item!r}: building the model failed: {type(e).__name__}: "
                         f"{_first_line(e)}") from None


def _first_line(e: Exception) -> str:
    lines = [line.strip() for line in str(e).splitlines() if line.strip()]
    return lines[0] if lines else ""


# -- casadi functions -> C -------------------------------------------------------------------------
def _renamed(f: ca.Function, name: str) -> ca.Function:
    """``f`` under a new name, its outputs densified (so every io is ``numel`` values)."""
    for i in range(f.n_in()):
        if not f.sparsity_in(i).is_dense():
            raise ValueError(f"{f.name()}: input {f.name_in(i)} is sparse; generated functions take "
                             f"dense inputs")
    if f.is_a("SXFunction"):
        ins = f.sx_in()
        # Common subexpressions merged (e.g. the cos/sin of each RK4 stage shared by the model and its
        # Jacobian: the EKF step's 76 trig calls become 7). The same operations on the same values, so
        # the C computes what the Python Function does, bit for bit.
        outs = ca.cse([ca.densify(o) for o in f.call(ins)])
    else:
        ins = f.mx_in()
        outs = [ca.densify(o) for o in f.call(ins)]
    return ca.Function(name, ins, outs, f.name_in(), f.name_out())


def _codegen(unit: str, functions: dict[str, ca.Function], precision: str,
             options: dict) -> tuple[str, str]:
    """Run casadi.CodeGenerator for ``functions`` (already renamed); returns (c text, h text)."""
    opts = dict(CODEGEN_OPTIONS)
    opts.update(options)
    opts["casadi_real"] = PRECISIONS[precision][1]
    opts["prefix"] = unit  # casadi appends "_"
    g = ca.CodeGenerator(unit, opts)
    for f in functions.values():
        g.add(f)
    with tempfile.TemporaryDirectory(prefix="slipest-codegen-") as tmp:
        g.generate(tmp + os.sep)
        c = Path(tmp, unit + ".c").read_text()
        h = Path(tmp, unit + ".h").read_text()
        for text in (c, h):
            if tmp in text or os.path.basename(tmp) in text:
                raise RuntimeError(f"casadi wrote the temporary path into {unit}: not reproducible")
    return c, h


def _strip_trailing(text: str) -> str:
    return "\n".join(line.rstrip() for line in text.rstrip("\n").split("\n")) + "\n"


def _finish_c(unit: str, text: str, precision: str, head: str, zero_writes: dict | None = None) -> str:
    """The generated C finished: includes, CasADi's NULL checks removed, float math; ``zero_writes``
    ({C function name: {output index: (rows, keep_diagonal)}}): those outputs' zero entries left
    unwritten (:func:`ctext.drop_zero_writes`)."""
    inc = "#include <math.h>\n"
    if inc not in text:
        raise RuntimeError(f"{unit}.c: casadi output without {inc.strip()}")
    text = text.replace(inc, inc + "#include <stdint.h>\n" + f'#include "{unit}.h"\n', 1)
    text = ctext.void_unused_params(ctext.drop_null_checks(text))
    left = ctext.null_checks(text)
    if left:
        raise RuntimeError(f"{unit}.c: {len(left)} NULL check(s) of arg/res left after drop_null_checks "
                           f"(first: {left[0]!r}): a CasADi output form it does not know")
    for cname, outputs in (zero_writes or {}).items():
        text, _ = ctext.drop_zero_writes(text, cname, outputs)
    if precision == "float":
        text = ctext.float_math(text)
    return head + _strip_trailing(text)


def _finish_h(unit: str, text: str, precision: str, head: str) -> str:
    ctype = PRECISIONS[precision][1]
    for macro in ("casadi_real", "casadi_int"):
        text, n = re.subn(rf"#ifndef {macro}\n#define {macro} [^\n]*\n#endif\n\n?", "", text)
        if n != 1:
            raise RuntimeError(f"{unit}.h: expected one {macro} definition block, found {n}")
    text = ctext.map_code(text, lambda s: re.sub(r"\bcasadi_int\b", CASADI_INT,
                                                  re.sub(r"\bcasadi_real\b", ctype, s)))
    guard = unit.upper() + "_H"
    return (head + f"#ifndef {guard}\n#define {guard}\n\n#include <stdint.h>\n\n"
            + _strip_trailing(text) + f"\n#endif /* {guard} */\n")


def _work_sizes(h_text: str, cname: str) -> dict[str, int]:
    sizes = {}
    for key in ("SZ_ARG", "SZ_RES", "SZ_IW", "SZ_W"):
        m = re.search(rf"^#define {re.escape(cname)}_{key} (\d+)$", h_text, re.M)
        if not m:
            raise RuntimeError(f"no {cname}_{key} in the casadi header")
        sizes[key] = int(m.group(1))
    return sizes


def model_files(target: Target, precisions: tuple[str, ...],
                estimators: tuple[EstimatorCodegen, ...] = DEFAULT_ESTIMATORS, required=(),
                notes: list[str] | None = None) -> dict[str, str]:
    """All files of one model: per estimator and precision a .c/.h, and the descriptor.

    An estimator that does not exist for the model (the SMO needs equations derived for the model) is
    an error when its name is in ``required`` (asked for by name), else left out with a line in
    ``notes``."""
    model = target.model
    if not _IDENT.fullmatch(model.name):
        raise ValueError(f"model name {model.name!r} is not a C identifier")
    files: dict[str, str] = {}
    infos: list[FunctionInfo] = []
    constants: dict[str, object] = {}
    generated: list[EstimatorCodegen] = []
    for est in estimators:
        try:
            functions = est.build(model)
        except (ValueError, TypeError, KeyError, RuntimeError, ArithmeticError) as e:
            raise ValueError(f"{model.name}: building the {est.name} functions failed: "
                             f"{type(e).__name__}: {_first_line(e)}") from None
        if functions is None:  # no such estimator for this model
            why = f"{model.name}: no {est.name} for this model ({est.unavailable})"
            if est.name in required:
                raise ValueError(why)
            if notes is not None:
                notes.append(why + ": not generated")
            continue
        generated.append(est)
        for key, value in est.macro_constants(model).items():
            constants[f"{macro_name(est.name)}_{macro_name(key)}"] = value
        sizes_by_precision = []
        for precision in precisions:
            p = PRECISIONS[precision][0]
            unit = f"{target.prefix}_{est.name}_{p}"
            renamed = {n: _renamed(f, f"{target.prefix}_{n}_{p}") for n, f in functions.items()}
            c, h = _codegen(unit, renamed, precision, dict(est.options))
            zero_writes = {}
            for n, outs in est.zero_outputs().items():
                f = renamed[n]
                zero_writes[f.name()] = {f.index_out(o): (f.size1_out(f.index_out(o)), keep_diag)
                                         for o, keep_diag in outs.items()}
            sizes_by_precision.append({n: _work_sizes(h, f.name()) for n, f in renamed.items()})
            head = banner(target, f"{est.name} ({est.summary})", precision, precisions, estimators,
                          extra=(CALLING_NOTE,))
            files[unit + ".c"] = _finish_c(unit, c, precision, head, zero_writes)
            files[unit + ".h"] = _finish_h(unit, h, precision, head)
        if any(s != sizes_by_precision[0] for s in sizes_by_precision):
            raise RuntimeError(f"{model.name} {est.name}: work sizes differ between precisions")
        for n, f in functions.items():
            infos.append(FunctionInfo(
                name=n, estimator=est.name,
                name_in=list(f.name_in()), name_out=list(f.name_out()),
                numel_in=[f.numel_in(i) for i in range(f.n_in())],
                numel_out=[f.numel_out(i) for i in range(f.n_out())],
                sizes=sizes_by_precision[0][n]))
    files.update(descriptor.model_descriptor(target, precisions, tuple(generated), infos, constants, estimators))
    return files


def generate_files(targets: list[Target], precisions: tuple[str, ...],
                   estimators: tuple[EstimatorCodegen, ...] = DEFAULT_ESTIMATORS, required=(),
                   notes: list[str] | None = None) -> dict[str, str]:
    """``{file name: text}`` for the models, precisions and estimators, plus the descriptor types
    header (the same whatever the selection); ``required``/``notes`` as for :func:`model_files`."""
    from . import status

    files = {TYPES_HEADER: descriptor.types_header(), status.STATUS_HEADER: status.status_header()}
    if "float" in precisions:
        files.update(math_f_files(precisions))
    files.update(motor_lag_files(precisions))
    for t in targets:
        files.update(model_files(t, precisions, estimators, required, notes))
    return files


def math_f_files(precisions: tuple[str, ...]) -> dict[str, str]:
    """slip_math_f.h/.c: the float build's math (ctext.SLIP_MATH_F), copied from codegen/c/ with the
    banner. Written into the generated folder rather than kept in runtime_c/ so that the folder alone
    still compiles when a user copies it into a firmware tree (the float files include the header)."""
    head = banner(None, "float math for the float build (sin, cos, tan, atan, atan2, floor, ceil, fmin, "
                  "fmax)", None, precisions, agnostic="model-agnostic float math")
    src = Path(__file__).resolve().parent / "c"
    return {name: head + (src / name).read_text() for name in (ctext.MATH_F_HEADER, "slip_math_f.c")}




#: File stem of the commanded wheel speeds' lag (slipest.models.command.MOTOR_LAG), model-agnostic.
MOTOR_LAG_UNIT = "slip_motor_lag"


def motor_lag_files(precisions: tuple[str, ...]) -> dict[str, str]:
    """slip_motor_lag_{d,f}.c/.h: the first-order motor lag of commanded wheel speeds
    (:data:`slipest.models.command.MOTOR_LAG`, the one rule), for the runtime's slip_command_lag_step."""
    from slipest.models import ranges
    from slipest.models.command import LAG_MAX, MOTOR_LAG

    files = {}
    for precision in precisions:
        p = PRECISIONS[precision][0]
        unit = f"{MOTOR_LAG_UNIT}_{p}"
        f = _renamed(MOTOR_LAG, unit)
        c, h = _codegen(unit, {unit: f}, precision, {})
        head = banner(None, "commanded wheel speed -> actual speed, first-order motor lag "
                      "(slipest.models.command.MOTOR_LAG)", precision, precisions,
                      agnostic="model-agnostic motor lag", extra=(CALLING_NOTE,))
        files[unit + ".c"] = _finish_c(unit, c, precision, head)
        guard = unit.upper() + "_H"
        limits = (f"/* the ranges of the lag's inputs (slipest.models.command.LAG_MAX, slipest.models.ranges.DT_MAX) */\n"
                  f"#define SLIP_MOTOR_LAG_TAU_MAX {LAG_MAX!r}\n#define SLIP_MOTOR_LAG_DT_MAX {ranges.DT_MAX!r}\n\n")
        files[unit + ".h"] = _finish_h(unit, h, precision, head).replace(
            f"#define {guard}\n\n", f"#define {guard}\n\n" + limits, 1)
    return files


# -- output folder ---------------------------------------------------------------------------------
_BANNER_MODEL = re.compile(r"\A/\*\n \* slipest generated code: DO NOT EDIT.*?\n \* model: +(\S+) ", re.S)


def stale_files(files: dict[str, str], out: Path, targets: list[Target]) -> list[str]:
    """Files in ``out`` that a generation of ``targets`` no longer writes: a ``slip_*.c/.h`` whose
    banner names one of the targets' models (files without the banner are never touched)."""
    if not out.is_dir():
        return []
    names = {t.name for t in targets}
    stale = []
    for p in sorted(out.iterdir()):
        if p.name in files or not p.is_file() or not re.fullmatch(r"slip_\w+\.[ch]", p.name):
            continue
        try:
            with open(p, errors="replace") as fh:
                head = fh.read(2000)
        except OSError:
            continue
        m = _BANNER_MODEL.match(head)
        if m and m.group(1) in names:
            stale.append(p.name)
    return stale


def write_files(files: dict[str, str], out: Path, targets: list[Target]) -> tuple[list[str], list[str]]:
    """Write the files whose text changed; remove this generation's stale files. Returns
    (written, removed).

    The changed files are written whole into a temporary folder inside ``out`` first and renamed into
    place only when all are written, so an error (a full disk) changes nothing in ``out``, and a kill
    leaves each file old or new, never cut; the next run removes a killed run's temporary folder."""
    out.mkdir(parents=True, exist_ok=True)
    recover_killed_runs(out)
    changed = [name for name, text in sorted(files.items())
               if not ((out / name).is_file() and (out / name).read_text() == text)]
    if changed:
        tmp = new_temp_dir(out)
        try:
            for name in changed:
                try:
                    with open(tmp / name, "w", newline="\n") as fh:
                        fh.write(files[name])
                        fh.flush()
                        os.fsync(fh.fileno())   # a late write error (ENOSPC) here, before any rename
                except OSError as e:
                    raise ValueError(f"{out}: cannot write {name}: {e.strerror or e}; no file in {out} was "
                                     f"changed") from None
            for name in changed:
                os.replace(tmp / name, out / name)
        finally:
            shutil.rmtree(tmp, ignore_errors=True)
    removed = stale_files(files, out, targets)
    for name in removed:
        (out / name).unlink()
    return changed, removed


def compare_files(files: dict[str, str], out: Path, targets: list[Target],
                  max_lines_per_file: int = 60, max_lines: int = 300) -> tuple[list[str], str]:
    """Compare a fresh generation with a folder: (names that differ, truncated unified diff)."""
    differ: list[str] = []
    chunks: list[str] = []
    total = 0
    omitted = 0
    for name in sorted(files):
        path = out / name
        old = path.read_text() if path.is_file() else None
        new = files[name]
        if old == new:
            continue
        differ.append(name)
        a = [] if old is None else old.splitlines(keepends=True)
        diff = list(difflib.unified_diff(a, new.splitlines(keepends=True),
                                         fromfile=f"{out}/{name}" if old is not None else "/dev/null",
                                         tofile=f"{name} (generated now)", n=2))
        lines = [d if d.endswith("\n") else d + "\n" for d in diff]
        if old is None:
            lines = lines[:3] + [f"... new file, {len(new.splitlines())} lines\n"]
        shown = lines[:max_lines_per_file]
        if total + len(shown) > max_lines:
            shown = shown[:max(0, max_lines - total)]
        omitted += len(lines) - len(shown)
        total += len(shown)
        chunks.extend(shown)
    for name in stale_files(files, out, targets):
        differ.append(name)
        chunks.append(f"--- {out}/{name}\n+++ (not generated any more: stale)\n")
    if omitted:
        chunks.append(f"... diff truncated: {omitted} more line(s) not shown\n")
    return differ, "".join(chunks)


def parse_precisions(value: str) -> tuple[str, ...]:
    if value == "both":
        return tuple(PRECISIONS)
    if value in PRECISIONS:
        return (value,)
    raise ValueError(f"--precision must be double, float or both, got {value!r}")
