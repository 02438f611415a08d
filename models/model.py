"""Model specifications and the CasADi functions built from them.

A model is a frozen, hashable *specification* (a dataclass holding the physical parameters) whose
class declares the names of its states, inputs and measurements and writes the continuous dynamics
and the measurement function as CasADi SX expressions. :class:`Model` turns a specification into the
CasADi Functions every estimator uses.

The physical parameters are run-time inputs, not constants (as acados does it): every Function takes
a last input ``p``, the spec's dataclass fields in declaration order (:attr:`Model.param_names`;
:attr:`Model.p` holds this spec's values). The Functions, their generated C and
:attr:`Model.spec_hash` therefore depend only on the model's *structure*; one generated C build
serves every vehicle of that structure, with the vehicle's parameters passed at run time.

- ``f_cont(x, u, p) -> x_dot``: continuous dynamics;
- ``f_disc(x, u, dt, p) -> x_next``: one classical RK4 step with the input held constant over ``dt``;
- ``f_inc(x, u, dt, p) -> x_next - x``: the same step's increment (``f_disc = x + f_inc``, the very
  same expression), for the UKF's differences of propagated sigma points (no subtraction of two
  absolute positions; angle states are not wrapped by either);
- ``h(x, u, p) -> z``: measurement function;
- ``F(x, u, dt, p) -> d f_disc / dx`` and ``H(x, u, p) -> d h / dx``: exact Jacobians (``casadi.jacobian``);
- ``observable(x, u, p) -> m``: per state, 1 where the state is observable at this operating point and
  0 where it is not (a wheel almost stopped makes its slip unobservable); estimators hold such states.

Time convention used throughout slipest: sample ``k`` of a recording carries ``t[k]``, the input
``u[k]`` that acted over the interval ``(t[k-1], t[k]]`` (an encoder speed is a count difference over
that interval) and the measurement ``z[k]`` taken at ``t[k]``. One estimator step consumes one sample:
predict over ``dt = t[k] - t[k-1]`` with ``u[k]``, then correct with ``z[k]``.

Adding a vehicle model is Python only: subclass :class:`ModelSpec`, declare the names, write
``dynamics`` and ``measurement`` (and ``observability`` if some states can become unobservable),
reading the parameters as ``self.<field>`` (they are CasADi symbols while the Functions are built, so
use them in expressions, not in Python ``if``). A field's unit and physical range may be declared as
``dataclasses.field(default=..., metadata={"unit": "m", "range": (1e-3, 10.0)})``, and the ranges of
the inputs and states in ``input_ranges`` / ``state_ranges`` (see :mod:`slipest.models.ranges`: the
estimators reject a value outside its range).
"""

from __future__ import annotations

import copy
import dataclasses
import hashlib
from functools import cached_property
from typing import ClassVar

import casadi as ca
import numpy as np

from . import ranges


@dataclasses.dataclass(frozen=True)
class ModelSpec:
    """Base class of a model specification. Subclasses are frozen dataclasses of their parameters."""

    name: ClassVar[str]
    states: ClassVar[tuple[str, ...]]
    inputs: ClassVar[tuple[str, ...]]
    measurements: ClassVar[tuple[str, ...]]
    #: States that are slip parameters: random-walk states in the filters, bounded in the MHE.
    slip_states: ClassVar[tuple[str, ...]]
    #: States and measurements that are angles in radians, wrapped to (-pi, pi] in residuals.
    angle_states: ClassVar[tuple[str, ...]] = ()
    angle_measurements: ClassVar[tuple[str, ...]] = ()
    #: Default bounds of each slip state (lower, upper), used by the MHE and, as the slips' physical
    #: range, by the Kalman filters (projection) and the input checks (x0); braking gives i < 0.
    slip_bounds: ClassVar[dict[str, tuple[float, float]]] = {}
    #: Physical range (lower, upper) of each input, and of each non-slip state (its measurements'
    #: range too) and of a measurement that reads no state; undeclared: ranges.GENERIC.
    input_ranges: ClassVar[dict[str, tuple[float, float]]] = {}
    state_ranges: ClassVar[dict[str, tuple[float, float]]] = {}
    measurement_ranges: ClassVar[dict[str, tuple[float, float]]] = {}
    #: Measurements delivered together with correlated errors (a GNSS fix's X, Y): gated together by
    #: the EKF/UKF/MHE (slipest.models.health); every other measurement is a group of its own.
    measurement_groups: ClassVar[tuple[tuple[str, ...], ...]] = ()
    #: The model kind whose hand-derived equations (the SMO's observer, its gains) serve this model too:
    #: a model that extends another (more states or measurements) names it; None: the model's own name.
    family: ClassVar[str | None] = None
    #: (heading state, east velocity measurement, north velocity measurement): where no measurement gives
    #: the heading at the first sample, the course of a ground velocity measured then (at least
    #: ranges.COURSE_MIN_SPEED) initialises it (Model.initial_state); None: the model has no such channels.
    course_heading: ClassVar[tuple[str, str, str] | None] = None

    @property
    def kind(self) -> str:
        """:attr:`family`, else :attr:`name`."""
        return self.family or self.name

    def dynamics(self, x: ca.SX, u: ca.SX) -> ca.SX:
        """Continuous dynamics x_dot = f(x, u) as an SX column."""
        raise NotImplementedError

    def measurement(self, x: ca.SX, u: ca.SX) -> ca.SX:
        """Measurement z = h(x, u) as an SX column."""
        raise NotImplementedError

    def observability(self, x: ca.SX, u: ca.SX) -> ca.SX:
        """Per state 1 (observable) or 0 (hold it): default everything observable."""
        return ca.SX.ones(len(self.states))

    def parameters(self) -> dict[str, float]:
        return dataclasses.asdict(self)

    def symbolic(self, p) -> "ModelSpec":
        """A copy whose parameter fields are the entries of ``p`` (SX, in declaration order), for
        building the Functions; not validated (``__post_init__`` checks the numeric values only)."""
        sym = copy.copy(self)
        for i, f in enumerate(dataclasses.fields(self)):
            object.__setattr__(sym, f.name, p[i])
        return sym


class Model:
    """CasADi functions of one :class:`ModelSpec`; see the module docstring for the list."""

    def __init__(self, spec: ModelSpec, name: str | None = None):
        """``name``: the model's name in generated C and reports (default: the spec class's ``name``);
        codegen names a user's instance after the attribute that holds it."""
        if not isinstance(spec, ModelSpec):
            raise TypeError(f"expected a ModelSpec, got {type(spec).__name__}")
        self.spec = spec
        self.name = spec.name if name is None else name
        self.states = tuple(spec.states)
        self.inputs = tuple(spec.inputs)
        self.measurements = tuple(spec.measurements)
        self.nx, self.nu, self.nz = len(self.states), len(self.inputs), len(self.measurements)
        unknown = set(spec.slip_states) - set(self.states)
        if unknown:
            raise ValueError(f"{spec.name}: slip states {sorted(unknown)} are not states")
        for decl, names in (("input_ranges", self.inputs), ("state_ranges", self.states),
                            ("measurement_ranges", self.measurements)):
            unknown = set(getattr(spec, decl)) - set(names)
            if unknown:
                raise ValueError(f"{spec.name}: {decl} names {sorted(unknown)}, not among {names}")
        fields = dataclasses.fields(spec)
        self.param_names = tuple(f.name for f in fields)
        self.param_units = tuple(str(f.metadata.get("unit", "")) for f in fields)
        #: Physical range of each parameter (lower, upper): its field's "range" metadata, else ranges.GENERIC.
        self.param_range = tuple(tuple(float(b) for b in f.metadata.get("range", ranges.GENERIC)) for f in fields)
        values = []
        for f, (lo, hi) in zip(fields, self.param_range):
            v = getattr(spec, f.name)
            if isinstance(v, bool) or not isinstance(v, (int, float, np.integer, np.floating)):
                raise ValueError(f"{spec.name}: parameter {f.name} must be a real number, got {v!r}")
            bad = ranges.check_range(f"{spec.name}: parameter {f.name}", float(v), lo, hi)
            if bad:
                raise ValueError(bad)
            values.append(float(v))
        #: This spec's parameter values, the ``p`` input of every Function.
        self.p = np.array(values, dtype=float)
        self.n_p = len(values)

        x = ca.SX.sym("x", self.nx)
        u = ca.SX.sym("u", self.nu)
        dt = ca.SX.sym("dt")
        p = ca.SX.sym("p", self.n_p)
        sym = spec.symbolic(p)
        xdot = ca.vec(sym.dynamics(x, u))
        z = ca.vec(sym.measurement(x, u))
        obs = ca.vec(sym.observability(x, u))
        if xdot.numel() != self.nx or z.numel() != self.nz or obs.numel() != self.nx:
            raise ValueError(f"{spec.name}: dynamics/measurement/observability sizes do not match the names")
        self.f_cont = ca.Function("f_cont", [x, u, p], [xdot], ["x", "u", "p"], ["xdot"])
        inc = self.rk4_increment(x, u, dt, p)
        x_next = x + inc  # = self.rk4(x, u, dt, p), the same expression
        self.f_disc = ca.Function("f_disc", [x, u, dt, p], [x_next], ["x", "u", "dt", "p"], ["x_next"])
        self.f_inc = ca.Function("f_inc", [x, u, dt, p], [inc], ["x", "u", "dt", "p"], ["inc"])
        self.h = ca.Function("h", [x, u, p], [z], ["x", "u", "p"], ["z"])
        self.F = ca.Function("F", [x, u, dt, p], [ca.jacobian(x_next, x)], ["x", "u", "dt", "p"], ["F"])
        self.H = ca.Function("H", [x, u, p], [ca.jacobian(z, x)], ["x", "u", "p"], ["H"])
        self.observable = ca.Function("observable", [x, u, p], [obs], ["x", "u", "p"], ["obs"])

    def rk4(self, x, u, dt, p):
        """One classical Runge-Kutta 4 step of the continuous dynamics, input held over dt."""
        return x + self.rk4_increment(x, u, dt, p)

    def rk4_increment(self, x, u, dt, p):
        """The increment ``dt/6 (k1 + 2 k2 + 2 k3 + k4)`` of :meth:`rk4`: ``rk4(x, u, dt, p) - x`` exactly."""
        f = self.spec.symbolic(p).dynamics
        k1 = ca.vec(f(x, u))
        k2 = ca.vec(f(x + dt / 2 * k1, u))
        k3 = ca.vec(f(x + dt / 2 * k2, u))
        k4 = ca.vec(f(x + dt * k3, u))
        return dt / 6 * (k1 + 2 * k2 + 2 * k3 + k4)

    # -- index helpers -------------------------------------------------------------------------
    def state_index(self, name: str) -> int:
        return self.states.index(name)

    @cached_property
    def slip_index(self) -> np.ndarray:
        return np.array([self.states.index(s) for s in self.spec.slip_states], dtype=int)

    @cached_property
    def angle_state_mask(self) -> np.ndarray:
        return np.array([s in self.spec.angle_states for s in self.states], dtype=bool)

    @cached_property
    def angle_measurement_mask(self) -> np.ndarray:
        return np.array([m in self.spec.angle_measurements for m in self.measurements], dtype=bool)

    @cached_property
    def translation_measurement(self) -> np.ndarray:
        """Per state, the index of the measurement that reads it as a plain translation, else -1.

        State i and measurement j qualify when h_j(x, u) is x_i itself, no other measurement, no
        dynamics and no observability depends on x_i, and neither is an angle (e.g. the positions X,
        Y; the single wheel's cumulative wheel angle theta). Shifting x_i and z_j by the same c then
        shifts every estimator's x_i by c and leaves everything else as it is (exactly, in exact
        arithmetic), so the C runtime's float build keeps these states relative to a local origin:
        float resolves 30 m to 2e-6 m, and that rounding of the stored state was most of the float
        build's slip error.
        """
        x = ca.SX.sym("x", self.nx)
        u = ca.SX.sym("u", self.nu)
        p = ca.SX.sym("p", self.n_p)
        xdot, z, obs = self.f_cont(x, u, p), self.h(x, u, p), self.observable(x, u, p)
        out = np.full(self.nx, -1, dtype=int)
        for i in range(self.nx):
            if self.angle_state_mask[i] or ca.depends_on(xdot, x[i]) or ca.depends_on(obs, x[i]):
                continue
            readers = [j for j in range(self.nz) if ca.depends_on(z[j], x[i])]
            if len(readers) == 1 and not self.angle_measurement_mask[readers[0]] \
                    and self.measured_state[readers[0]] == i:
                out[i] = readers[0]
        return out

    @cached_property
    def measurement_groups(self) -> tuple[tuple[int, ...], ...]:
        """The gate's measurement groups as measurement indices: the spec's ``measurement_groups``,
        then each remaining measurement alone, ordered by their first measurement."""
        groups = [tuple(self.measurements.index(n) for n in g) for g in self.spec.measurement_groups]
        taken = [j for g in groups for j in g]
        if len(set(taken)) != len(taken):
            raise ValueError(f"{self.spec.name}: measurement_groups name a measurement twice")
        groups += [(j,) for j in range(self.nz) if j not in taken]
        return tuple(sorted(groups, key=lambda g: g[0]))

    @cached_property
    def measurement_group(self) -> np.ndarray:
        """Per measurement, the index of its group in :attr:`measurement_groups`."""
        out = np.zeros(self.nz, dtype=int)
        for g, idx in enumerate(self.measurement_groups):
            out[list(idx)] = g
        return out

    @cached_property
    def measured_state(self) -> np.ndarray:
        """Per measurement, the index of the state it reads as it is (h_j(x, u) is x_i identically), else -1.

        For such a measurement, h_j(x + s) - h_j(x) is s_i exactly: the UKF uses that instead of the
        difference of two evaluated measurements (angles included: the heading measurement of the
        skid-steer reads phi). Unlike :attr:`translation_measurement` this says nothing about the
        dynamics.
        """
        x = ca.SX.sym("x", self.nx)
        u = ca.SX.sym("u", self.nu)
        z = self.h(x, u, ca.SX.sym("p", self.n_p))
        out = np.full(self.nz, -1, dtype=int)
        for j in range(self.nz):
            for i in range(self.nx):
                if ca.is_equal(z[j], x[i]):
                    out[j] = i
                    break
        return out

    def slip_bounds(self) -> tuple[np.ndarray, np.ndarray]:
        """Lower and upper bound per state: the slip bounds, +-inf elsewhere."""
        lo = np.full(self.nx, -np.inf)
        hi = np.full(self.nx, np.inf)
        for name, (a, b) in self.spec.slip_bounds.items():
            lo[self.state_index(name)], hi[self.state_index(name)] = a, b
        return lo, hi

    @cached_property
    def input_range(self) -> tuple[np.ndarray, np.ndarray]:
        """Lower and upper physical bound per input (:mod:`slipest.models.ranges`)."""
        return self._ranges(self.inputs, self.spec.input_ranges)

    @cached_property
    def state_range(self) -> tuple[np.ndarray, np.ndarray]:
        """Lower and upper physical bound per state: the slip bounds for the slips, else state_ranges."""
        lo, hi = self._ranges(self.states, self.spec.state_ranges)
        for name, (a, b) in self.spec.slip_bounds.items():
            lo[self.state_index(name)], hi[self.state_index(name)] = a, b
        return lo, hi

    @cached_property
    def measurement_range(self) -> tuple[np.ndarray, np.ndarray]:
        """Lower and upper physical bound per measurement: the range of the state it reads (its
        magnitude is bounded as the state's), else measurement_ranges."""
        lo, hi = self._ranges(self.measurements, self.spec.measurement_ranges)
        s_lo, s_hi = self.state_range
        for j, i in enumerate(self.measured_state):
            if i >= 0:
                lo[j], hi[j] = s_lo[i], s_hi[i]
        return lo, hi

    @staticmethod
    def _ranges(names, declared) -> tuple[np.ndarray, np.ndarray]:
        pairs = [declared.get(n, ranges.GENERIC) for n in names]
        return (np.array([float(a) for a, _ in pairs]).reshape(-1), np.array([float(b) for _, b in pairs]).reshape(-1))

    @cached_property
    def course_index(self) -> tuple[int, int, int]:
        """(heading state, east velocity, north velocity measurement) indices of ``course_heading``, -1s if none."""
        c = self.spec.course_heading
        if c is None:
            return (-1, -1, -1)
        return (self.states.index(c[0]), self.measurements.index(c[1]), self.measurements.index(c[2]))

    def initial_state(self, z0) -> np.ndarray:
        """A first guess from one measurement (NaN: not measured): states measured directly are copied,
        the rest 0; a heading no measurement gives is the course of the measured ground velocity
        (``course_heading``) if it is at least ranges.COURSE_MIN_SPEED (forward motion without sideslip
        assumed), else 0. The C runtime's slip_initial_state is the same rule (descriptor: course_*)."""
        x0 = np.zeros(self.nx)
        z0 = np.asarray(z0, dtype=float).reshape(-1)
        measured = np.zeros(self.nx, dtype=bool)
        for j, m in enumerate(self.measurements):
            if m in self.states and np.isfinite(z0[j]):
                x0[self.states.index(m)] = z0[j]
                measured[self.states.index(m)] = True
        k, je, jn = self.course_index
        if k >= 0 and not measured[k] and np.isfinite(z0[je]) and np.isfinite(z0[jn]) \
                and z0[je] * z0[je] + z0[jn] * z0[jn] >= ranges.COURSE_MIN_SPEED ** 2:   # as the C
            x0[k] = np.arctan2(z0[jn], z0[je])
        return x0

    @cached_property
    def spec_hash(self) -> str:
        """SHA-256 (first 16 hex digits) of the model's *structure*: the spec class, the names of its
        states, inputs, measurements and parameters, its slip, angle and bound declarations, the
        physical ranges, and the serialised model Functions (whose parameters are symbolic inputs).

        Parameter values are not part of it: one generated C build serves every vehicle of this
        structure, its parameters passed at run time. Generated code carries the hash, and every place
        where Python and C meet compares it with the Python model's.
        """
        spec = self.spec
        h = hashlib.sha256()
        h.update(f"{type(spec).__module__}.{type(spec).__qualname__}".encode())
        h.update(repr((self.states, self.inputs, self.measurements, self.param_names, tuple(spec.slip_states),
                       tuple(spec.angle_states), tuple(spec.angle_measurements),
                       sorted(spec.slip_bounds.items()))).encode())
        # the physical ranges (the generated descriptor carries them)
        h.update(repr([np.asarray(v).tolist() for v in (*self.input_range, *self.state_range,
                                                          *self.measurement_range)] + [self.param_range]).encode())
        if spec.course_heading is not None:   # the initial heading's rule (the C's slip_initial_state)
            h.update(repr(("course_heading", tuple(spec.course_heading), ranges.COURSE_MIN_SPEED)).encode())
        for f in (self.f_cont, self.h, self.observable):
            h.update(f.serialize().encode())
        return h.hexdigest()[:16]

    def __repr__(self):
        return f"Model({self.spec!r})" if self.name == self.spec.name else f"Model({self.spec!r}, name={self.name!r})"


def rk4_steps(f, x, h, n: int):
    """``n`` classical Runge-Kutta 4 steps of size ``h`` of ``x_dot = f(x)`` (CasADi expressions or
    numbers): the truth integrators of the scenarios and the simulator."""
    for _ in range(n):
        k1 = f(x)
        k2 = f(x + h / 2 * k1)
        k3 = f(x + h / 2 * k2)
        k4 = f(x + h * k3)
        x = x + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
    return x


def wrap_angle(a):
    """Wrap to (-pi, pi] as ``a - 2 pi ceil((a - pi) / (2 pi))``; numbers, numpy arrays and CasADi
    expressions.

    The same function as ``atan2(sin a, cos a)`` with one ``ceil`` instead of three libm calls (and
    their derivatives: d/da = 1, casadi's derivative of ceil being 0): ``(a - pi) / (2 pi)`` lies in
    (-1, 0] exactly when a lies in (-pi, pi], where the ceil is 0 and the result is a itself, bit for
    bit (atan2 gives a to about one ulp); a = -pi maps to pi (atan2 gives -pi or pi there, by the
    rounding of sin: the same angle); outside, k = ceil(..) is the integer with a - 2 pi k in
    (-pi, pi], up to the rounding of 2 pi k (~1e-15 relative for the angles of a step). In the EKF's
    generated C it replaced the sin/cos/atan2 triple of each wrapped residual.
    """
    if isinstance(a, (ca.SX, ca.MX, ca.DM)):
        return a - TWO_PI * ca.ceil((a - np.pi) / TWO_PI)
    return a - TWO_PI * np.ceil((np.asarray(a, dtype=float) - np.pi) / TWO_PI)


TWO_PI = 2 * np.pi
