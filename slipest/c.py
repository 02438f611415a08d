"""The C runtime in-process: the generated C run from Python with the Python runners' API.

A C runner holds a caller-owned runtime struct (``slip_ekf_t`` ...) in Python memory and calls the
runtime's own init / step / reset through cffi; ``step``, ``run`` and ``reset`` are those of
:class:`slipest.models.estimator.Estimator` (same input checks, same run loop, same results)::

    from slipest import c
    from slipest.models.ekf import EKF
    ekf = EKF(model, tuning)
    ekf_c = c.from_python(ekf)                  # the C build of this runner's settings (double)
    res = ekf_c.run(t, U, Z, mask)              # a RunResult, as ekf.run(t, U, Z, mask)
    ekf_c.reset(x0); ekf_c.step(u, z, dt)       # one step at a time, as ekf.step
    c.EKF(model, precision="float")             # or from a model (None settings: the C's defaults)

``run`` makes the steps in one C loop (the binding's slip_binding_run): the same steps as
``Estimator.run``, without Python in between (0.3-1.6 us per step instead of the tens of us of the
Python checks and results around each C step).

The library is ``libslipest_runtime.so`` of a generated folder (default generated/) and a precision,
built with CMake on first use (said on stderr) under build/ of the repository, incrementally
afterwards (:mod:`slipest.codegen.runtime`). Its declarations come from the build itself
(``slipest_cdef.h``: the public header preprocessed for that build), and the sizes of the structs a
runner uses are checked against the library's own. Every runner passes the model's parameters
(``model.p``) to the C (``cfg.params``): the generated C depends only on the model's structure. A C
step that returns an error (negative ``slip_status_t``; the C keeps its state) raises what the Python
runner raises: :class:`InputError` for an argument or a non-finite input, ``FloatingPointError`` for
a result the step rejected. A model whose structure hash differs from the generated C's, and
settings that the generated C fixes otherwise, are refused with :class:`BindingError`.
"""

from __future__ import annotations

import contextlib
import hashlib
import sys
import time
from pathlib import Path

import numpy as np

from slipest.codegen import runtime
from slipest.models.health import HealthOptions
from slipest.models.estimator import (Estimator, InputError, RunResult, Status, StepResult, Tuning, as_vector,
                                      check_recording, check_step_inputs)
from slipest.models.model import Model


class BindingError(RuntimeError):
    """The C runtime cannot run this (not built, model or estimator not in the build, a structure hash
    or a setting that differs from the generated C's): one line."""


# -- the library --------------------------------------------------------------------------------

class Runtime:
    """One build of the C runtime loaded in-process: ``ffi``, ``lib``, ``precision``, ``real`` (numpy
    dtype of slip_real_t), ``generated`` (the folder it was built from)."""

    def __init__(self, so: Path, cdef: Path, precision: str, generated: Path):
        self.ffi = _ffi(cdef)
        self.lib = self.ffi.dlopen(str(so))
        self.path, self.precision, self.generated = so, precision, generated
        self.real = np.dtype(np.float32 if precision == "float" else np.float64)
        lib, ffi = self.lib, self.ffi
        self._c_sizes = {ffi.string(lib.slip_binding_type_name(i)).decode(): lib.slip_binding_type_size(i)
                         for i in range(lib.slip_binding_type_count())}
        self._names = {ffi.typeof(name): name for name in self._c_sizes}  # struct tags -> the table's names
        initial, run = ffi.typeof(lib.slip_initial_state).args, ffi.typeof(lib.slip_binding_run).args
        self.real_p, self.u8_p = initial[1], initial[2]
        self.double_p, self.i32_p, self.i64_p = run[3], run[9], run[10]
        if not (self.real_p.item.cname == precision and self._c_sizes["slip_real_t"] == self.real.itemsize):
            raise BindingError(f"{so}: slip_real_t is {self.real_p.item.cname}, not {precision}")

    def check(self, ctype, name: str | None = None):
        """``ctype`` (a cffi type), its size checked against the library's (slip_binding_type_size) of
        ``name`` (default its own name)."""
        name = name or self._names.get(ctype, ctype.cname)
        if name not in self._c_sizes:
            raise BindingError(f"{self.path}: {name} is not in the library's type table (slip_binding.c)")
        if self.ffi.sizeof(ctype) != self._c_sizes[name]:
            raise BindingError(f"{self.path}: {name} is {self._c_sizes[name]} bytes in the library, "
                               f"{self.ffi.sizeof(ctype)} in its declarations for cffi: rebuild it")
        return ctype

    def check_layout(self):
        """Every type of the library's size table (a runner checks the ones it uses)."""
        for name in self._c_sizes:
            self.check(self.ffi.typeof(name), name)

    def descriptor(self, model: Model):
        """The compiled-in descriptor of ``model``, checked against it: the structure hash (the runtime's
        slip_model_check_hash), the sizes and the parameter names."""
        ffi, lib = self.ffi, self.lib
        d = lib.slip_find_model(model.name.encode())
        if d == ffi.NULL:
            have = [ffi.string(lib.slip_model_at(i).name).decode() for i in range(lib.slip_model_count())]
            raise BindingError(f"model {model.name}: not in the C runtime built from {self.generated} "
                               f"(it has {', '.join(have) or 'none'}; slipest codegen --model ... --out DIR)")
        if lib.slip_model_check_hash(d, model.spec_hash.encode()) != lib.SLIP_OK:
            raise BindingError(f"model {model.name}: the generated C in {self.generated} is of structure hash "
                               f"{ffi.string(d.spec_hash).decode()}, the Python model's is {model.spec_hash}: "
                               f"regenerate it (slipest codegen --model ...)")
        names = tuple(ffi.string(d.param_names[i]).decode() for i in range(d.n_params))
        if (d.nx, d.nu, d.nz, names) != (model.nx, model.nu, model.nz, model.param_names):
            raise BindingError(f"model {model.name}: C sizes and parameters {(d.nx, d.nu, d.nz, names)}, Python "
                               f"{(model.nx, model.nu, model.nz, model.param_names)}")
        return d

    def status_name(self, status: int) -> str:
        return self.ffi.string(self.lib.slip_status_name(status)).decode()


_LOADED: dict[tuple, Runtime] = {}


def _ffi(cdef: Path):
    """The cffi FFI of the declarations ``cdef``, through a module cffi writes beside it once (cffi's
    out-of-line ABI mode: the declarations parsed at build time, ~0.2 s, not at every load; the module
    loads in a few ms)."""
    import importlib.util
    import io
    import os

    import cffi

    name = "_slipest_ffi_" + hashlib.sha256(str(cdef.resolve()).encode()).hexdigest()[:12]
    module = cdef.with_name(name + ".py")
    if not module.exists() or module.stat().st_mtime < cdef.stat().st_mtime:
        builder = cffi.FFI()
        builder.cdef(cdef.read_text())
        builder.set_source(name, None)
        tmp = module.with_suffix(f".{os.getpid()}.tmp")
        with contextlib.redirect_stdout(io.StringIO()):  # cffi says "generating ..."
            builder.emit_python_code(str(tmp))
        os.replace(tmp, module)  # whole or not at all, for another process loading it
    spec = importlib.util.spec_from_file_location(name, module)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod.ffi


def load(precision: str = "double", generated: Path | str | None = None, build_dir: Path | str | None = None,
         log=sys.stderr) -> Runtime:
    """The runtime of ``precision`` for a generated folder (default generated/), built if needed
    (into ``build_dir``, default build/runtime_c-<precision>-...) and loaded once per process."""
    gen = Path(generated or runtime.GENERATED_DIR).resolve()
    key = (precision, gen, None if build_dir is None else Path(build_dir).resolve())
    if key not in _LOADED:
        try:
            so, cdef = runtime.shared_library(precision, gen, build_dir, log=log)
        except runtime.RuntimeBuildError as e:
            raise BindingError(str(e)) from None
        _LOADED[key] = Runtime(so, cdef, precision, gen)
    return _LOADED[key]


def available_estimators(generated: Path | str | None = None) -> tuple[str, ...]:
    """Estimators the C runtime runs with a generated folder (the MHE when the folder holds its C)."""
    return runtime.generated_estimators(generated)


# -- runners ------------------------------------------------------------------------------------

_NUMPY = {"double": "f8", "float": "f4", "int32_t": "i4", "uint32_t": "u4", "int": "i4", "uint8_t": "u1"}


def _struct_dtype(ffi, ctype) -> np.dtype:
    """A numpy dtype laid out as the cffi struct ``ctype`` (its scalar and array members), so an array of
    such structs reads as one numpy array."""
    names, formats, offsets = [], [], []
    for name, f in ctype.fields:
        t = f.type
        if t.kind == "array":
            names.append(name), formats.append((_NUMPY[t.item.cname], t.length)), offsets.append(f.offset)
        elif t.kind == "primitive":
            names.append(name), formats.append(_NUMPY[t.cname]), offsets.append(f.offset)
    return np.dtype({"names": names, "formats": formats, "offsets": offsets, "itemsize": ffi.sizeof(ctype)})


class CRunner(Estimator):
    """A C runtime estimator with the runner API. Subclasses name the C type (``_c``: ekf, ukf, smo, mhe),
    fill its config (``_config``) and say which out-struct members make the step ``info`` (``_info``)."""

    _c = ""
    takes_R = False
    no_R_reason = "this C runner takes R at init (its tuning); a per-call R: the C EKF/UKF or the Python runners"

    def __init__(self, model: Model, precision: str = "double", generated: Path | str | None = None,
                 build_dir: Path | str | None = None, log=sys.stderr):
        super().__init__(model)
        rt = self.runtime = load(precision, generated, build_dir, log)
        self.precision = precision
        ffi, lib, real = rt.ffi, rt.lib, rt.real
        self._init, self._step_c = getattr(lib, f"slip_{self._c}_init"), getattr(lib, f"slip_{self._c}_step")
        self._state_c = getattr(lib, f"slip_{self._c}_state")
        init, step = ffi.typeof(self._init).args, ffi.typeof(self._step_c).args
        state_p, model_p, cfg_p, out_p = init[0], init[1], init[2], step[5]
        for t in (state_p, model_p, cfg_p, out_p):
            rt.check(t.item)
        self._desc = rt.descriptor(model)
        self._est = ffi.new(state_p)
        self._out = ffi.new(out_p)
        self._out_dtype = _struct_dtype(ffi, out_p.item)
        self._out_record = np.frombuffer(ffi.buffer(self._out), dtype=self._out_dtype)
        # the C reads a step's inputs from these arrays
        self._u, self._z = np.zeros(model.nu, real), np.zeros(model.nz, real)
        self._mask = np.zeros(model.nz, np.uint8)
        self._pu, self._pz, self._pmask = self._ptr(self._u), self._ptr(self._z), self._bytes(self._mask)
        keep: list = []  # the config's arrays, alive until init has read them
        cfg = ffi.new(cfg_p)
        self._config(cfg, keep)
        self._set_params(cfg, keep)
        status = self._init(self._est, self._desc, cfg)
        if status < 0:
            what = rt.status_name(status)
            if status == lib.SLIP_ERR_MODEL:
                raise BindingError(f"{self.name}: no usable generated {self.name} for {model.name} in the C runtime "
                                   f"built from {rt.generated} ({what}; a build whose SLIPEST_ESTIMATORS leaves it out?)")
            raise InputError(f"{self.name} (C): the settings were refused: {what}")

    # -- helpers --------------------------------------------------------------------------------
    def _ptr(self, a: np.ndarray):
        return self.runtime.ffi.from_buffer(self.runtime.real_p, a)

    def _bytes(self, a: np.ndarray):
        return self.runtime.ffi.from_buffer(self.runtime.u8_p, a)

    def _array(self, values, keep: list, n: int | None = None):
        """A slip_real_t pointer to a copy of ``values`` (column-major), kept alive in ``keep``; NULL for None."""
        if values is None:
            return self.runtime.ffi.NULL
        a = np.asarray(values, dtype=float).reshape(-1, order="F").astype(self.runtime.real)
        if n is not None and a.size != n:
            raise InputError(f"{self.name} (C): expected {n} values, got {a.size}")
        keep.append(a)
        return self._ptr(a)

    def _set_params(self, cfg, keep: list):
        """The model's parameters (the vehicle's, not the ones the C was generated with)."""
        if self.model.n_p:
            cfg.params = self._array(self.model.p, keep, self._desc.n_params)

    def _check_generated(self, settings: dict, defaults):
        """Settings that the generated C fixes (members of the descriptor's smo_defaults / mhe_defaults)
        equal a Python runner's (a number as this build stores it), else BindingError naming both."""
        ffi, differ = self.runtime.ffi, []
        fields = dict(self.runtime.check(ffi.typeof(defaults).item).fields)
        for k, v in settings.items():
            c = getattr(defaults, k)
            if fields[k].type.kind == "pointer":  # a string
                c, want = ffi.string(c).decode(), v
            elif isinstance(v, (bool, np.bool_, int)):
                c, want = type(v)(c), v
            else:
                c, want = float(c), float(np.asarray(v, dtype=self.runtime.real))
            if c != want:
                differ.append((k, c, v))
        if differ:
            raise BindingError(f"{self.name}: the generated C has {', '.join(f'{k}={c!r}' for k, c, _ in differ)}; "
                               f"this runner {', '.join(f'{k}={v!r}' for k, _, v in differ)} (regenerate the C with "
                               f"these options)")

    def _error(self, status: int, what: str) -> Exception:
        """A negative C status as the Python runners' exception (the C state is unchanged)."""
        lib, name = self.runtime.lib, self.runtime.status_name(status)
        if status in (lib.SLIP_ERR_ARGUMENT, lib.SLIP_ERR_NONFINITE, lib.SLIP_ERR_RANGE):
            return InputError(f"{self.name} (C {self.precision}): {what} refused: {name}; state kept")
        return FloatingPointError(f"{self.name} (C {self.precision}): {what} rejected: {name}; state kept")

    def _check(self, status: int, what: str):
        if status < 0:
            raise self._error(status, what)

    def _info(self, rec: np.ndarray) -> dict:
        """The step ``info`` of out-struct records (a 1-d array of them: per key, one row per record)."""
        raise NotImplementedError

    def _x(self, rec: np.ndarray) -> np.ndarray:
        return rec["x"][:, : self.model.nx].astype(float)

    # -- the runner API -------------------------------------------------------------------------
    def reset(self, x0=None, z0=None, **kw):
        """Start from ``x0``, or from the first measurement ``z0`` (the runtime's slip_initial_state:
        measured states copied where finite, slips 0); as the Python runner's reset."""
        m = self.model
        zv = None if z0 is None else as_vector(z0, m.nz, "z0")
        if x0 is None:
            if zv is None:
                raise InputError("reset: give x0 or a first measurement z0")
            x0 = np.zeros(m.nx, self.runtime.real)
            zc, mc = self._measurement(zv)
            self._check(self.runtime.lib.slip_initial_state(self._desc, self._ptr(zc), self._bytes(mc),
                                                            self._ptr(x0)), "z0")
        x0 = as_vector(x0, m.nx, "x0")
        if not np.all(np.isfinite(x0)):
            raise InputError(f"x0: non-finite initial state {list(x0)}")
        self._reset(x0, zv, **kw)
        self.initialised = True
        self.t_last = None
        self._pending = None

    def _measurement(self, z) -> tuple[np.ndarray, np.ndarray]:
        """(z with non-finite entries 0, mask 1 where finite) in the C's types."""
        ok = np.isfinite(z)
        return np.where(ok, z, 0.0).astype(self.runtime.real), ok.astype(np.uint8)

    def _step(self, u, z, dt, mask):
        with np.errstate(over="ignore"):  # a float build: a value beyond float's range is its SLIP_ERR_NONFINITE
            self._u[:] = u
            self._z[:] = z
        self._mask[:] = mask
        self._check(self._step_c(self._est, self._pu, self._pz, self._pmask, dt, self._out), "step")
        rec = self._out_record
        info = {k: v[0] for k, v in self._info(rec).items()}
        self._accepted(info)
        return _no_commit, StepResult(self._x(rec)[0], Status(int(rec["warnings"][0])), info)

    def _accepted(self, info: dict):
        """Bookkeeping of an accepted step (the SMO's violation counts)."""

    #: the arrays the C reads its inputs from and writes its out struct into: bound to C pointers
    _snapshot_by_reference = ("_u", "_z", "_mask", "_out_record")

    def _snapshot(self) -> dict:
        """As the Python runners', with the bytes of the C state (for predict/update)."""
        snap = super()._snapshot()
        snap["_c_state"] = bytes(self.runtime.ffi.buffer(self._est))
        return snap

    def _restore(self, snapshot: dict):
        snapshot = dict(snapshot)
        self.runtime.ffi.buffer(self._est)[:] = snapshot.pop("_c_state")
        super()._restore(snapshot)

    def run(self, t, U, Z, mask=None, x0=None, progress=None, keep_rejected: bool = False,
            timed: bool = False, continue_: bool = False) -> RunResult:
        """As :meth:`Estimator.run` (same checks, reset, steps and results), the steps in one C loop
        (``continue_=True``: the Python loop of :meth:`Estimator.run`, one C step per sample).

        ``keep_rejected``: a step whose result the C rejects keeps the state and the run goes on, the
        next step predicting over the interval since the last accepted one (as ``slipest estimate``
        does); its status is the C's negative code, its estimate the kept state, its info rows NaN.
        ``timed``: ``info["step_ns"]``, each C step's duration (clock_gettime, in C).
        """
        if continue_:
            if keep_rejected or timed:
                raise InputError(f"{self.name} (C): run(continue_=True) runs step by step: no keep_rejected, timed")
            return Estimator.run(self, t, U, Z, mask, x0=x0, progress=progress, continue_=True)
        m, rt = self.model, self.runtime
        ffi = rt.ffi
        t, U, Z, M = check_recording(m, t, U, Z, mask)
        K = t.size
        self._start_run(x0, np.where(M[0] == 1, Z[0], np.nan))
        x_start = self.state_estimate()
        n = K - 1
        with np.errstate(over="ignore"):
            Uc = np.ascontiguousarray(U[1:], dtype=rt.real)
            Zc = np.ascontiguousarray(np.where(M[1:] == 1, Z[1:], 0.0), dtype=rt.real)
        Mc = np.ascontiguousarray(np.where(M[1:] == 1, 1, np.where(M[1:] == 0, 0, 2)), dtype=np.uint8)
        rec = np.zeros(max(n, 1), dtype=self._out_dtype)  # the steps' out structs
        status = np.zeros(n, np.int32)
        ns = np.zeros(n, np.int64) if timed else None
        t_start = time.perf_counter()
        done = rt.lib.slip_binding_run(getattr(rt.lib, f"SLIP_BINDING_{self._c.upper()}"), self._est, n,
                                       ffi.from_buffer(rt.double_p, np.ascontiguousarray(t)), self._ptr(Uc),
                                       self._ptr(Zc), self._bytes(Mc), int(keep_rejected), ffi.from_buffer(rec),
                                       ffi.from_buffer(rt.i32_p, status),
                                       ffi.NULL if ns is None else ffi.from_buffer(rt.i64_p, ns))
        elapsed = time.perf_counter() - t_start
        if done < 0:
            raise BindingError(f"{self.name}: slip_binding_run refused its arguments")
        if done and status[done - 1] < 0 and (not keep_rejected or done < n or status[done - 1] in (
                rt.lib.SLIP_ERR_ARGUMENT, rt.lib.SLIP_ERR_NONFINITE, rt.lib.SLIP_ERR_RANGE)):
            self._raise_at(done, t, U, Z, M, status)
        rec = rec[:n]
        ok = status >= 0
        # a rejected step's estimate is the kept one: the last accepted step's (or the reset's)
        x_all = np.vstack([x_start[None, :], self._x(rec)])
        last_ok = np.maximum.accumulate(np.where(np.concatenate([[True], ok]), np.arange(K), 0))
        info = self._info(rec)
        if not ok.all():
            info = {k: np.where(ok.reshape((-1,) + (1,) * (v.ndim - 1)), v, np.nan) for k, v in info.items()}
        self._accepted_run({k: v[ok] for k, v in info.items()})
        if timed:
            info["step_ns"] = ns
        st = np.concatenate([[0], np.where(ok, rec["warnings"].astype(np.int64), status)])
        if progress is not None:
            progress(n, n)
        self.t_last = float(t[last_ok[-1]])  # the time of the last accepted sample
        return RunResult(self.name, t, x_all[last_ok], st, info, elapsed / max(n, 1))

    def _accepted_run(self, info: dict):
        """Bookkeeping of a run's accepted steps (info rows of those steps)."""

    def _raise_at(self, done: int, t, U, Z, M, status):
        """The exception of the step that stopped the C loop, as Estimator.run raises it: an input error
        with the sample and the Python check's message (the C's when the Python checks pass)."""
        k, s = done, int(status[done - 1])
        err = self._error(s, "step")
        if isinstance(err, FloatingPointError):
            raise err
        accepted = np.flatnonzero(status[: k - 1] >= 0)
        t_last = t[accepted[-1] + 1] if accepted.size else t[0]
        try:
            check_step_inputs(self.model, U[k], Z[k], t[k] - t_last, M[k])
        except InputError as e:
            err = e
        raise InputError(f"sample {k} (t = {t[k]:g}): {err}") from None

    def state_estimate(self) -> np.ndarray:
        p = self._state_c(self._est)
        if p == self.runtime.ffi.NULL:
            raise InputError(f"{self.name}: call reset(x0) before state_estimate()")
        return np.frombuffer(self.runtime.ffi.buffer(p, self.model.nx * self.runtime.real.itemsize),
                             dtype=self.runtime.real).astype(float)

    def _config(self, cfg, keep: list):
        raise NotImplementedError


def _no_commit():
    """The C step has already kept or replaced its state."""


def _health_summary(est: CRunner) -> dict:
    """The C's health counters since the last reset, as :meth:`slipest.models.health.Health.summary`."""
    c = getattr(est.runtime.lib, f"slip_{est._c}_health")(est._est)
    if c == est.runtime.ffi.NULL:
        raise InputError(f"{est.name}: call reset(x0) first")
    return {"steps": int(c.steps), "gated_steps": int(c.gated_steps),
            "gated_channels": {n: int(c.gated_channels[j]) for j, n in enumerate(est.model.measurements)},
            "reopened": int(c.reopened), "diverged_steps": int(c.diverged_steps),
            "rejected_steps": int(c.rejected_steps), "start_reopened": int(c.start_reopened)}


def _set_health(cfg, h: HealthOptions | None):
    """The config's health member from HealthOptions (None: the descriptor's health_defaults)."""
    if h is not None:
        cfg.health.gate_probability, cfg.health.reopen_after = h.gate_probability, h.reopen_after
        cfg.health.divergence_window = h.divergence_window
        cfg.health.divergence_probability = h.divergence_probability
        cfg.health.start_reopen_s = h.start_reopen_s


class _Tuned(CRunner):
    """A runner with a Tuning and a covariance (EKF, UKF, MHE): ``tuning`` None takes the generated
    model's default tuning (the C's NULL q, r, p0); reset takes an initial covariance P0."""

    #: The Python runner's message for a P0 of the wrong shape ({n}: nx; {shape}: the shape given).
    _p0_shape_message = "P0: expected a finite ({n}, {n}) matrix, got shape {shape}"

    def __init__(self, model: Model, tuning: Tuning | None = None, health: HealthOptions | None = None, **build):
        self.tuning = None if tuning is None else tuning.check(model)
        self.health_options = health
        super().__init__(model, **build)

    def _config(self, cfg, keep):
        t = self.tuning
        if t is not None:
            cfg.q, cfg.r, cfg.p0 = self._array(t.q, keep), self._array(t.r, keep), self._array(t.p0, keep)
        _set_health(cfg, self.health_options)

    def health_summary(self) -> dict:
        return _health_summary(self)

    def run(self, *args, **kwargs) -> RunResult:
        res = super().run(*args, **kwargs)
        res.health = self.health_summary()
        return res

    def reset(self, x0=None, z0=None, P0=None):
        """As the Python runner's reset, optionally with an initial covariance P0 (default the configured p0)."""
        super().reset(x0=x0, z0=z0, P0=P0)

    def _reset(self, x0, z0=None, P0=None):
        keep: list = []
        n = self.model.nx
        if P0 is not None and np.shape(P0) != (n, n):
            raise InputError(self._p0_shape_message.format(n=n, shape=np.shape(P0)))
        reset = getattr(self.runtime.lib, f"slip_{self._c}_reset")
        self._check(reset(self._est, self._array(x0, keep), self._array(P0, keep)), "reset")


class _Kalman(_Tuned):
    """EKF / UKF. A per-call R goes to the C for that step (``slip_*_set_noise``), then the configured
    one is set back."""

    takes_R = True

    def _step(self, u, z, dt, mask, r=None):
        if r is None:
            return super()._step(u, z, dt, mask)
        set_noise = getattr(self.runtime.lib, f"slip_{self._c}_set_noise")
        keep: list = []
        self._check(set_noise(self._est, self._array(r, keep, self.model.nz)), "R")
        try:
            return super()._step(u, z, dt, mask)
        finally:
            self._check(set_noise(self._est, self._array(self._configured_r(), keep)), "R")

    def _configured_r(self) -> np.ndarray:
        if self.tuning is not None:
            return self.tuning.r
        nz, rt = self.model.nz, self.runtime
        return np.frombuffer(rt.ffi.buffer(self._desc.r, nz * rt.real.itemsize), dtype=rt.real).astype(float)

    def covariance(self) -> np.ndarray:
        """The current covariance (nx, nx)."""
        n = self.model.nx
        p = getattr(self.runtime.lib, f"slip_{self._c}_covariance")(self._est)
        buf = self.runtime.ffi.buffer(p, n * n * self.runtime.real.itemsize)
        return np.frombuffer(buf, dtype=self.runtime.real).astype(float).reshape(n, n, order="F")

    def _info(self, rec):
        m = self.model
        return {"innovation": rec["innovation"][:, : m.nz].astype(float), "nis": rec["nis"].astype(float),
                "P_diag": rec["p_diag"][:, : m.nx].astype(float), "mask_used": rec["mask_used"][:, : m.nz].astype(float)}


class EKF(_Kalman):
    """The C runtime's EKF (slip_ekf_*): the Python EKF's API."""

    name = "ekf"
    _c = "ekf"


class UKF(_Kalman):
    """The C runtime's UKF (slip_ukf_*): the Python UKF's API (sigma-point parameters: the generated ones)."""

    name = "ukf"
    _c = "ukf"


class SMO(CRunner):
    """The C runtime's SMO (slip_smo_*). ``gains``: the model's gains in its order (None: the generated
    defaults); ``cutoff_hz`` None: the generated default; ``filter_method`` "zoh" or "tustin" (None:
    the runtime's default). The observer's other options are those it was generated with.
    ``violations`` counts the steps at which each Lyapunov condition failed since the last reset.
    ``tuning`` (None: the generated model's) and ``health``: its innovation gate (slipest.models.smo,
    "Health"); ``run`` gives the C's health counters."""

    name = "smo"
    _c = "smo"

    def __init__(self, model: Model, tuning: Tuning | None = None, gains=None, cutoff_hz: float | None = None,
                 filter_method: str | None = None, structure: dict | None = None, health: HealthOptions | None = None,
                 **build):
        from slipest.models.smo import FILTER_METHODS

        self.tuning = None if tuning is None else tuning.check(model)
        self.health_options = health

        if filter_method not in (None, *FILTER_METHODS):
            raise InputError(f"filter_method: one of {', '.join(FILTER_METHODS)}, got {filter_method!r}")
        self._gains, self._cutoff_hz = gains, cutoff_hz
        self._filter_method = None if filter_method is None else FILTER_METHODS.index(filter_method)
        super().__init__(model, **build)
        if structure is not None:  # SMOOptions.structure() of a Python runner: must be the generated step's
            self._check_generated(structure, self._desc.smo_defaults)
        from slipest.models.smo import CONDITIONS

        self.conditions = CONDITIONS.get(model.spec.kind, tuple(f"c{i}" for i in range(self._est.n_conditions)))
        self.violations = {c: 0 for c in self.conditions}

    def _config(self, cfg, keep):
        lib = self.runtime.lib
        defaults = self.runtime.ffi.new(self.runtime.ffi.typeof(cfg))
        have_defaults = lib.slip_smo_default_config(self._desc, defaults) == lib.SLIP_OK
        if self._gains is None and not have_defaults:
            raise BindingError(f"smo: the generated C of {self.model.name} has no default gains; give gains")
        fn = lib.slip_model_function(self._desc, b"smo_step")
        n_gains = None if fn == self.runtime.ffi.NULL else fn.numel_in[5]
        cfg.gains = defaults.gains if self._gains is None else self._array(self._gains, keep, n_gains)
        cfg.cutoff_hz = defaults.cutoff_hz if self._cutoff_hz is None else float(self._cutoff_hz)
        # the positions in FILTER_METHODS are the runtime's slip_lpf_method_t values
        cfg.filter_method = defaults.filter_method if self._filter_method is None else self._filter_method
        cfg.dt = 0.0  # the low-pass filter designed for each new dt, as the Python runner
        t = self.tuning
        if t is not None:
            cfg.r, cfg.p0 = self._array(t.r, keep), self._array(t.p0, keep)  # the gate's (no q: slipest.models.smo)
        _set_health(cfg, self.health_options)

    def _reset(self, x0, z0=None):
        keep: list = []
        ffi = self.runtime.ffi
        zc, mc = (None, None) if z0 is None else self._measurement(z0)
        self._check(self.runtime.lib.slip_smo_reset(self._est, self._array(x0, keep),
                                                    ffi.NULL if zc is None else self._ptr(zc),
                                                    ffi.NULL if mc is None else self._bytes(mc)), "reset")
        self.violations = {c: 0 for c in self.conditions}

    def _info(self, rec):
        e, nx = self._est, self.model.nx
        info = {k: rec[k][:, :n].astype(float) for k, n in (
            ("violation", e.n_conditions), ("bound", e.n_conditions), ("bound_model", e.n_conditions),
            ("s", e.n_s), ("eq", e.n_eq))}
        info["observable"] = rec["observable"][:, :nx].astype(float)
        info["nis"] = rec["nis"].astype(float)
        info["mask_used"] = rec["mask_used"][:, : self.model.nz].astype(float)
        return info

    def _accepted(self, info):
        for c, v in zip(self.conditions, info["violation"]):
            self.violations[c] += int(v > 0)

    def _accepted_run(self, info):
        for c, n in zip(self.conditions, np.count_nonzero(info["violation"] > 0, axis=0)):
            self.violations[c] += int(n)

    def health_summary(self) -> dict:
        return _health_summary(self)

    def run(self, *args, **kwargs) -> RunResult:
        res = super().run(*args, **kwargs)
        res.info["violation_counts"] = dict(self.violations)
        res.health = self.health_summary()
        return res


class MHE(_Tuned):
    """The C runtime's MHE (slip_mhe_*, projected Gauss-Newton over the generated window). None settings
    take the runtime's defaults (the generated model's tuning and slip bounds, its SLIP_<MODEL>_MHE_*
    constants); ``N`` (None: the descriptor's default) up to the build's ``slip_mhe_horizon_max()``;
    ``est_factor`` "off" turns the error-estimate stop off; ``rti`` True: the real-time iteration mode.
    ``float_tol``: the tolerance a float build runs with (MHEOptions.float_tol; None: ``tol``, else the
    float descriptor's default); a double build runs with ``tol``."""

    name = "mhe"
    _c = "mhe"
    _p0_shape_message = "P0: expected a finite symmetric ({n}, {n}) matrix"

    def __init__(self, model: Model, tuning: Tuning | None = None, N: int | None = None, bounds=None,
                 max_iter: int | None = None, tol: float | None = None, n_ls: int | None = None,
                 q_floor: float | None = None, est_factor: float | str | None = None, rti: bool | None = None,
                 loop: dict | None = None, float_tol: float | None = None, **build):
        self._bounds = bounds
        if build.get("precision") == "float" and float_tol is not None:
            tol = float_tol
        self._opts = {"max_iter": max_iter, "tol": tol, "n_ls": n_ls, "q_floor": q_floor, "N": N}
        self._est_factor = -1.0 if est_factor == "off" else est_factor
        self._rti = rti
        self.rti = bool(rti)
        self.N = N
        super().__init__(model, tuning, **build)
        if N is None:
            self.N = int(self.runtime.lib.slip_mhe_horizon(self._desc))
        if loop is not None:  # the loop's constants of a Python runner (ls_beta, max_rate): the runtime's
            self._check_generated(loop, self._desc.mhe_defaults)

    def _config(self, cfg, keep):
        super()._config(cfg, keep)
        n_max = int(self.runtime.lib.slip_mhe_horizon_max())
        if self.N is not None and not 1 <= self.N <= n_max:
            raise BindingError(f"mhe: this C build holds windows N = 1 to {n_max}, not {self.N} "
                               f"(CMake -DSLIPEST_MHE_N_MAX={self.N})")
        nx = self.model.nx
        if self._bounds is not None:
            lo, hi = self._bounds
            cfg.lb, cfg.ub = self._array(lo, keep, nx), self._array(hi, keep, nx)
        for k, v in self._opts.items():
            if v is not None:
                if not v > 0:  # 0 would mean "the default" to the C
                    raise InputError(f"{k}: must be > 0, got {v!r}")
                setattr(cfg, k, v)
        if self._est_factor is not None:
            cfg.est_factor = float(self._est_factor)
        if self._rti is not None:
            cfg.rti = 1 if self._rti else -1

    def _info(self, rec):
        nx = self.model.nx
        return {"iterations": rec["iterations"].astype(np.int64), "converged": rec["converged"] != 0,
                "cost": rec["cost"].astype(float), "x_ekf": rec["x_ekf"][:, :nx].astype(float),
                "P_bar_diag": rec["p_bar_diag"][:, :nx].astype(float), "n_active": rec["n_active"].astype(np.int64),
                "nis": rec["nis"].astype(float), "mask_used": rec["mask_used"][:, : self.model.nz].astype(float)}


class MHERTI(MHE):
    """The C runtime's MHE in its real-time iteration mode (Python's MHERTI, ``mhe_rti``)."""

    name = "mhe_rti"

    def __init__(self, model: Model, tuning: Tuning | None = None, **settings):
        settings["rti"] = True
        super().__init__(model, tuning, **settings)


RUNNERS = {"ekf": EKF, "ukf": UKF, "smo": SMO, "mhe": MHE, "mhe_rti": MHERTI}


def python_settings(py: Estimator) -> tuple[type[CRunner], dict]:
    """(C runner class, its settings) for a Python runner: tuning, gains and filter, MHE options. The
    settings the generated C fixes (UKF sigma-point parameters, the SMO's structural options, the MHE's
    solver) must be the ones it was generated with, else BindingError."""
    m = py.model
    if py.name in ("ekf", "ukf"):
        if py.name == "ukf":
            from slipest.codegen.registry import ukf_constants

            gen = ukf_constants(m)
            if (py.alpha, py.beta, py.kappa) != (gen["ALPHA"], gen["BETA"], gen["KAPPA"]):
                raise BindingError(f"ukf: the generated C has alpha, beta, kappa = {gen['ALPHA']}, {gen['BETA']}, "
                                   f"{gen['KAPPA']}; this runner {py.alpha}, {py.beta}, {py.kappa}")
        return RUNNERS[py.name], {"tuning": py.tuning, "health": py.health.options}
    if py.name == "smo":
        return SMO, {"tuning": py.tuning, "health": py.health.options, "gains": py.gains_vector, "cutoff_hz": py.cutoff_hz, "filter_method": py.filter_method,
                     "structure": py.options.structure()}
    if py.name in ("mhe", "mhe_rti"):
        if py.solver != "gn":
            raise BindingError(f"mhe: the C runtime runs the Gauss-Newton solver, not {py.solver!r}")
        o = py.options
        return RUNNERS[py.name], {"tuning": py.tuning, "health": py.health.options, "N": py.N, "bounds": (py.lb, py.ub), "max_iter": py.max_iter,
                     "tol": py.tol, "float_tol": o.float_tol, "n_ls": py.n_ls, "q_floor": py.q_floor,
                     "est_factor": "off" if py.est_factor is None else py.est_factor, "rti": o.rti,
                     "loop": {"ls_beta": o.ls_beta, "max_rate": o.max_rate}}
    raise BindingError(f"{py.name}: not in the C runtime (it runs {', '.join(RUNNERS)})")


def from_python(py: Estimator, precision: str = "double", generated: Path | str | None = None,
                build_dir: Path | str | None = None, log=sys.stderr) -> CRunner:
    """The C runner of a Python runner's settings (:func:`python_settings`), for the same model."""
    cls, settings = python_settings(py)
    return cls(py.model, **settings, precision=precision, generated=generated, build_dir=build_dir, log=log)


# -- commanded wheel speeds -----------------------------------------------------------------------

class CommandLag:
    """The C runtime's motor lag of commanded inputs (slip_command_lag_init / slip_command_lag_step,
    whose rule is the generated slip_motor_lag): ``step(u, dt)`` as
    :class:`slipest.models.command.CommandLag`'s. ``lags``: per input, the lag (s) of a commanded
    input, 0 for an encoder. A refused lag or sample raises ValueError (the lag keeps its state)."""

    def __init__(self, lags, precision: str = "double", generated: Path | str | None = None,
                 build_dir: Path | str | None = None, log=sys.stderr):
        rt = self.runtime = load(precision, generated, build_dir, log)
        lib, ffi = rt.lib, rt.ffi
        lags = np.asarray(lags, dtype=float).reshape(-1)
        self.n = lags.size
        self._lag = ffi.new(ffi.getctype(rt.check(ffi.typeof("slip_command_lag_t")), "*"))
        self._u, self._out = np.zeros(self.n, rt.real), np.zeros(self.n, rt.real)
        tau = np.ascontiguousarray(lags, dtype=rt.real)
        s = lib.slip_command_lag_init(self._lag, self.n, ffi.from_buffer(rt.real_p, tau))
        if s != lib.SLIP_OK:
            raise ValueError(f"command lag (C): lags {lags.tolist()} refused: {rt.status_name(s)} (each 0 for an "
                             f"encoder or in (0, 60] s, at most SLIP_NU_MAX inputs)")
        self._pu, self._pout = ffi.from_buffer(rt.real_p, self._u), ffi.from_buffer(rt.real_p, self._out)

    def step(self, u, dt=None) -> np.ndarray:
        """One sample: the commands and encoder speeds ``u`` to the estimator's inputs (the first sample
        in steady state, ``dt`` not read)."""
        lib = self.runtime.lib
        self._u[:] = np.asarray(u, dtype=float).reshape(-1)
        s = lib.slip_command_lag_step(self._lag, self._pu, 0.0 if dt is None else float(dt), self._pout)
        if s != lib.SLIP_OK:
            raise ValueError(f"command lag (C): sample {np.asarray(u).tolist()}, dt {dt!r} refused: "
                             f"{self.runtime.status_name(s)}")
        return self._out.astype(float)


def actual_speeds(t, cmd, tau: float, precision: str = "double") -> np.ndarray:
    """:func:`slipest.models.command.actual_speeds` by the C runtime (:class:`CommandLag`, one input):
    the estimators' inputs (K,) from the commands ``cmd`` (K,) sampled at ``t`` (K,)."""
    t = np.asarray(t, dtype=float).reshape(-1)
    cmd = np.asarray(cmd, dtype=float).reshape(-1)
    if t.size != cmd.size or t.size < 1:
        raise ValueError(f"actual_speeds: t and cmd must have the same size >= 1, got {t.size} and {cmd.size}")
    lag = CommandLag([tau], precision)
    out = np.empty(t.size)
    out[0] = lag.step(cmd[:1])[0]
    for k in range(1, t.size):
        out[k] = lag.step(cmd[k:k + 1], t[k] - t[k - 1])[0]
    return out
