"""Health of an estimator run (EKF, UKF, MHE; the SMO with the innovation variance of its gate,
:mod:`slipest.models.smo` "Health"): innovation gating and a divergence test on the
normalised innovation squared (NIS), and the counters a run reports. One set of rules for Python and
the C runtime (runtime_c/src/health.c mirrors :class:`Health` line by line; the defaults of
:class:`HealthOptions` reach the C through the generated descriptor's ``health_defaults``).

Measurement groups. The channels a sensor delivers together and whose innovations are correlated
(the GNSS position X, Y: one fix, one horizontal error ellipse; the Doppler velocity v_e, v_n) form a
group (``ModelSpec.measurement_groups``); every other channel is a group of its own. A group with k
of its channels present in a step has, for a consistent filter, a NIS
``nis_g = y_g^T S_gg^-1 y_g`` distributed chi-square with k degrees of freedom (Bar-Shalom, Li and
Kirubarajan, "Estimation with Applications to Tracking and Navigation", 2001, sec. 5.4.2), y_g the
group's prior innovation and S_gg its block of the innovation covariance S (the generated
``ekf_gate`` / ``ukf_gate`` Functions compute every group's NIS from the step's own prediction).

Gate (validation gate, Bar-Shalom et al. sec. 2.5.2, per group): a group whose nis_g exceeds the
chi-square quantile ``chi2_quantile(gate_probability, k)`` is masked out of that step's update and
counted (``Status.GATED``). The joint NIS of a step bounds every group's (a marginal quadratic form is
at most the joint one: ``y^T S^-1 y = y_g^T S_gg^-1 y_g + (the conditional rest) >= nis_g``), so the
filters first run the step with every present channel, and only when its NIS exceeds the smallest
threshold of the present groups evaluate the gate Function and, if a group fails, run the step again
with the reduced mask: a consistent filter pays one step (P(chi2_3 > 10.8) = 1.3 %).

Re-opening. A gate alone locks a filter out after a real jump (a re-acquired GNSS fix, a filter that
has drifted): every later measurement of that group fails as well. So after ``reopen_after``
consecutive rejections of a group (steps in which it was present), it is accepted again, and stays
accepted while it fails, until its NIS is back inside the gate (then the count restarts): a spike
shorter than ``reopen_after`` samples is rejected, a lasting change is followed. Each such forced
acceptance is counted (``reopened``).

Divergence (a consistency test over a moving window, Bar-Shalom et al. sec. 5.4.2, the time-average
NIS): over the last ``divergence_window`` steps whose update used a measurement, the sum of the
updates' NIS (after gating) against ``chi2_quantile(divergence_probability, D)``, D the sum of their
measured channels (degrees of freedom); above it, the step is flagged ``Status.DIVERGED``. The test
runs once the window holds ``divergence_window`` steps.

Re-opening a held slip at a start (``start_reopen_s``; issue 11 item 2). A slip the model calls
unobservable (``Status.SLIP_HELD``: the wheel stopped) keeps its estimate and its variance while it is
held: the Kalman steps add no process noise to it and give it no gain (the EKF's rank-one consider
updates, the UKF's zeroed gain rows), so its variance stays as it was when the vehicle stopped (to
rounding) and only its cross-covariances with the measured states move. With ``start_reopen_s``
finite, a slip observable again after a held stretch of at least that many seconds gets, after that
step, its prior back: its variance P0[i, i], its cross-covariances 0 (:func:`reopen_slip`, on the
covariance factor), counted in ``start_reopened``. The EKF and UKF re-open their covariance, the MHE
its arrival EKF's (the arrival cost of later windows and the fallback). Off by default (inf): on the
simulator's scenarios (docs/bench/start-reopen.md, three seeds) every setting that re-opened made the
EKF's and UKF's slip RMSE worse, or at best 0.0002 better with the slip angle's worse; the MHE (one
seed) was as good, on sim_turns with encoders better, at 0.5 s: not a case for one default of all three.

Chi-square quantiles (:func:`chi2_quantile`): exact for 1 and 2 degrees of freedom (z_{(1+p)/2}^2 and
-2 ln(1 - p)), the Wilson-Hilferty cube (Wilson and Hilferty 1931) above: at p = 0.999 within 1.8 % of
the exact quantile from 3 degrees of freedom on, 0.3 % from 20 on (the divergence window's sums), tested
against scipy. The C runtime takes the thresholds and the divergence test's quantiles of the default
probabilities from its descriptor (:func:`gate_thresholds`, :func:`divergence_constants`, written by
``slipest codegen``: correctly rounded in float), and computes the same formulas in its precision
(slip_real_t) for other probabilities; built with SLIPEST_HEALTH_ANY_PROBABILITY=OFF it has no quantile
code (no erfc, exp, log linked) and refuses a probability other than the default or 1.
"""

from __future__ import annotations

import dataclasses
import math
import statistics

import numpy as np

from .estimator import InputError, as_number
from .status import Status

#: Largest divergence window (the C runtime's ring buffer, SLIP_HEALTH_WINDOW_MAX).
WINDOW_MAX = 64
#: Largest reopen_after (a count of steps).
REOPEN_MAX = 1_000_000


@dataclasses.dataclass(frozen=True)
class HealthOptions:
    """Gate and divergence settings of the EKF, UKF, SMO and MHE runners: the one place of their defaults
    (``slipest codegen`` writes them into the descriptor's ``health_defaults``, which the C runtime
    takes for every setting its config leaves 0)."""

    #: Probability mass inside the gate of a group (chi-square quantile of its present channels);
    #: 1.0: no gate. 0.999: a consistent filter loses one measurement in a thousand.
    gate_probability: float = 0.999
    #: A group rejected this many times in a row is accepted again until it passes (module docstring).
    reopen_after: int = 10
    #: Steps with a measurement in the divergence window.
    divergence_window: int = 20
    #: The window's NIS sum above the chi-square quantile of this probability: DIVERGED; 1.0: no test.
    divergence_probability: float = 0.999
    #: s: a held slip observable again after a held stretch at least this long gets its prior covariance
    #: back (module docstring); inf: never (the default: measured worse, docs/bench/start-reopen.md).
    start_reopen_s: float = math.inf

    def __post_init__(self):
        for name in ("gate_probability", "divergence_probability"):
            v = as_number(name, getattr(self, name))
            if not 0.5 <= v <= 1.0:
                raise InputError(f"{name}: must be in [0.5, 1] (1: off), got {getattr(self, name)!r}")
            object.__setattr__(self, name, v)
        for name, most in (("reopen_after", REOPEN_MAX), ("divergence_window", WINDOW_MAX)):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, (int, np.integer)) or not 1 <= v <= most:
                raise InputError(f"{name}: expected an integer from 1 to {most}, got {v!r}")
            object.__setattr__(self, name, int(v))
        v = as_number("start_reopen_s", self.start_reopen_s)
        if not v > 0:
            raise InputError(f"start_reopen_s: must be > 0 s (inf: never), got {self.start_reopen_s!r}")
        object.__setattr__(self, "start_reopen_s", v)


def reopen_slip(L: np.ndarray, P: np.ndarray, i: int, p0_ii: float) -> tuple[np.ndarray, np.ndarray]:
    """(L', P'): the covariance P = L L^T with slip i's row and column set to the prior's (P'[i, i] =
    p0_ii, its cross-covariances 0), and its lower Cholesky factor L' from L (the C runtime's
    slip_reopen_slip, loop for loop). With the blocks before i, i and after it: L' keeps L's rows and
    columns before i, row i becomes sqrt(p0_ii) e_i^T, and the trailing block becomes the factor of
    ``L_22 L_22^T + v v^T`` (v = L[i+1:, i], the column i gave the states after it): a rank-one
    update by Givens rotations (Golub and Van Loan, Matrix Computations, 4th ed., sec. 6.5.4), no
    subtraction, so L' stays a factor of a positive definite matrix in float too."""
    L, P = L.copy(), P.copy()
    n = L.shape[0]
    v = [0.0] * n
    for k in range(n):
        if k > i:
            v[k] = L[k, i]
            L[k, i] = 0.0
        elif k < i:
            L[i, k] = 0.0
        P[i, k] = P[k, i] = 0.0
    L[i, i] = math.sqrt(p0_ii)
    P[i, i] = p0_ii
    for k in range(i + 1, n):
        lkk, vk = L[k, k], v[k]
        r = math.sqrt(lkk * lkk + vk * vk)
        L[k, k] = r
        for j in range(k + 1, n):
            ljk = L[j, k]
            L[j, k] = (lkk * ljk + vk * v[j]) / r
            v[j] = (lkk * v[j] - vk * ljk) / r
    return L, P


def normal_quantile(p: float) -> float:
    """The standard normal quantile (inverse CDF) of p in (0, 1)."""
    return statistics.NormalDist().inv_cdf(p)


def chi2_quantile(p: float, k: float) -> float:
    """The chi-square quantile of probability p with k >= 1 degrees of freedom (inf for p = 1): exact
    for k = 1, 2; Wilson-Hilferty for k >= 3 (module docstring)."""
    if p >= 1.0:
        return math.inf
    if k == 1:
        return normal_quantile(0.5 + 0.5 * p) ** 2
    if k == 2:
        return -2.0 * math.log1p(-p)
    c = 2.0 / (9.0 * k)
    return k * (1.0 - c + normal_quantile(p) * math.sqrt(c)) ** 3


def largest_group(model) -> int:
    """The most channels of one measurement group of ``model``: the gate thresholds' extent (Python's
    Health and the descriptor's health_defaults alike)."""
    return max((len(g) for g in model.measurement_groups), default=1)


def gate_thresholds(p: float, largest: int) -> list[float]:
    """The gate threshold of a group with k = 1..largest present channels: chi2_quantile(p, k) (all inf
    for p = 1). The C runtime's defaults (the descriptor's health_defaults.gate_threshold) are these."""
    return [chi2_quantile(p, k) for k in range(1, largest + 1)]


def divergence_constants(p: float) -> tuple[float, float, float]:
    """(z, z1, chi2_2): normal_quantile(p), normal_quantile((1 + p) / 2) and chi2_quantile(p, 2), what
    chi2_quantile(p, D) needs for any D besides a square root (Wilson-Hilferty for D >= 3). The C
    runtime's divergence test evaluates the window's quantile from these every step (no log, exp or
    erfc per step); its defaults (the descriptor's health_defaults) are these. p = 1 (no test):
    (0, 0, inf), the quantile being inf for every D."""
    if p >= 1.0:
        return 0.0, 0.0, math.inf
    return normal_quantile(p), normal_quantile(0.5 + 0.5 * p), chi2_quantile(p, 2)


#: The counters of a run, in the order of the C runtime's slip_health_counters_t.
COUNTERS = ("steps", "gated_steps", "gated_channels", "reopened", "diverged_steps", "rejected_steps",
            "start_reopened")


class Health:
    """Gate, re-opening and divergence state of one estimator, and its counters (module docstring).

    Used by a runner per step as: ``plan = health.plan(mask)``; ``plan.needs_gate(nis_full)``; if so
    ``plan.gate(group_nis)`` -> the reduced mask; ``plan.update(nis, mask_used)`` -> the status bits;
    ``plan.commit()`` with the step's commit (a rejected step changes no gate or window state; it
    counts in ``rejected_steps``, :meth:`reject`).
    """

    def __init__(self, model, options: HealthOptions | None = None):
        self.options = o = options or HealthOptions()
        if not isinstance(o, HealthOptions):
            raise InputError(f"health: expected HealthOptions, got {type(o).__name__}")
        self.model = model
        self.groups = [np.asarray(g, dtype=int) for g in model.measurement_groups]
        #: gate threshold by the number of present channels of a group (index 0 unused)
        self.threshold = [math.inf] + gate_thresholds(o.gate_probability, largest_group(model))
        self.reset()

    def reset(self):
        """Gate and window state empty, counters 0 (a run starts with a reset)."""
        nz = self.model.nz
        self.consecutive = np.zeros(len(self.groups), dtype=int)
        self.ring_nis = [0.0] * self.options.divergence_window
        self.ring_dof = [0] * self.options.divergence_window
        self.ring_count = 0
        self.ring_pos = 0
        #: per state: seconds of the current held stretch (slips only; start_reopen_s)
        self.standing = [0.0] * self.model.nx
        self.counters = {"steps": 0, "gated_steps": 0, "gated_channels": np.zeros(nz, dtype=int), "reopened": 0,
                         "diverged_steps": 0, "rejected_steps": 0, "start_reopened": 0}

    def reject(self):
        """A step that raised (covariance not positive definite, non-finite result): counted only."""
        self.counters["rejected_steps"] += 1

    def summary(self) -> dict:
        """The counters as plain numbers (gated_channels per measurement name), for a RunResult."""
        c = dict(self.counters)
        c["gated_channels"] = {n: int(v) for n, v in zip(self.model.measurements, c["gated_channels"])}
        return c

    def plan(self, mask) -> "HealthPlan":
        return HealthPlan(self, np.asarray(mask, dtype=float))


class HealthPlan:
    """One step's gate and divergence decisions, applied to its :class:`Health` by :meth:`commit`."""

    def __init__(self, health: Health, mask: np.ndarray):
        self.h = health
        self.mask = mask
        self.present = [int(np.sum(mask[g])) for g in health.groups]
        self.consecutive = health.consecutive.copy()
        self.gated = np.zeros(mask.size, dtype=int)
        self.reopened = 0
        self.status = Status.OK
        self.window = None
        self.standing = list(health.standing)
        self.reopen: list[int] = []

    def needs_gate(self, nis_full: float) -> bool:
        """The full step's NIS above the smallest threshold of a present group (else every group passes)."""
        thr = [self.h.threshold[k] for k in self.present if k > 0]
        return bool(thr) and nis_full > min(thr)

    def gate(self, group_nis) -> np.ndarray:
        """The mask without the groups that fail their gate (re-opening applied)."""
        mask = self.mask.copy()
        K = self.h.options.reopen_after
        for g, (idx, k) in enumerate(zip(self.h.groups, self.present)):
            if k == 0:
                continue
            if not group_nis[g] > self.h.threshold[k]:
                self.consecutive[g] = 0
            elif self.consecutive[g] < K:
                self.consecutive[g] += 1
                self.gated[idx] = self.mask[idx].astype(int)
                mask[idx] = 0.0
            else:
                self.reopened += 1
        if np.any(self.gated):
            self.status |= Status.GATED
        return mask

    def passed(self):
        """No gate needed: every present group passed (its consecutive count restarts)."""
        for g, k in enumerate(self.present):
            if k > 0:
                self.consecutive[g] = 0

    def update(self, nis: float, mask_used) -> Status:
        """The divergence test with this step's update NIS over its measured channels; the step's bits."""
        h, o = self.h, self.h.options
        dof = int(np.sum(mask_used))
        if dof > 0:
            ring_nis, ring_dof = list(h.ring_nis), list(h.ring_dof)
            ring_nis[h.ring_pos], ring_dof[h.ring_pos] = float(nis), dof
            count = min(h.ring_count + 1, o.divergence_window)
            self.window = (ring_nis, ring_dof, count, (h.ring_pos + 1) % o.divergence_window)
            if count == o.divergence_window:
                total = 0.0
                for v in ring_nis:
                    total += v
                if total > chi2_quantile(o.divergence_probability, sum(ring_dof)):
                    self.status |= Status.DIVERGED
        return self.status

    def starts(self, obs, dt: float) -> list[int]:
        """The slips to re-open after this step (module docstring), from its ``obs`` (per state, 0: held)
        and ``dt``: each held slip's stretch grows by dt; an observable one whose stretch reached
        start_reopen_s is re-opened (and its stretch restarts)."""
        T = self.h.options.start_reopen_s
        for i in self.h.model.slip_index:
            if obs[i] == 0:
                self.standing[i] += dt
            else:
                if self.standing[i] >= T:
                    self.reopen.append(int(i))
                self.standing[i] = 0.0
        return self.reopen

    def reopened_factor(self, L: np.ndarray, P: np.ndarray, p0: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(L, P) with the slips of :meth:`starts` re-opened to the prior ``p0`` (:func:`reopen_slip`, in
        index order)."""
        for i in self.reopen:
            L, P = reopen_slip(L, P, i, float(p0[i, i]))
        return L, P

    def commit(self):
        h = self.h
        h.standing = self.standing
        h.consecutive = self.consecutive
        if self.window is not None:
            h.ring_nis, h.ring_dof, h.ring_count, h.ring_pos = self.window
        c = h.counters
        c["steps"] += 1
        c["gated_channels"] = c["gated_channels"] + self.gated
        c["gated_steps"] += int(bool(self.status & Status.GATED))
        c["reopened"] += self.reopened
        c["diverged_steps"] += int(bool(self.status & Status.DIVERGED))
        c["start_reopened"] += len(self.reopen)
