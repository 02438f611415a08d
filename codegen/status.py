"""``slip_status.h``: the status codes of slipest.models.status as the C runtime's enum, warning mask,
names and severity order (one table for both sides; the runtime's slipest.h includes the header)."""

from __future__ import annotations

from slipest.models import status

#: The generated status header (model-agnostic, one per output folder).
STATUS_HEADER = "slip_status.h"


def c_name(code: status.StatusCode) -> str:
    """``SLIP_OK``, ``SLIP_WARN_<name>`` or ``SLIP_ERR_<name>``."""
    if code.value == 0:
        return "SLIP_" + code.name
    return ("SLIP_WARN_" if code.value > 0 else "SLIP_ERR_") + code.name


def status_header() -> str:
    from .common import banner

    head = banner(None, "none (status codes: slipest.models.status)", None, (), agnostic="model-agnostic status codes")
    warnings = sorted(status.WARNINGS, key=lambda w: w.value)
    codes = [status.OK, *warnings, *status.ERRORS]
    width = max(len(c_name(c)) for c in codes) + 6

    def entry(c: status.StatusCode) -> str:
        return f"    {(c_name(c) + ' = ' + str(c.value) + ','):<{width}} /**< {c.doc} */"

    lines = [head.rstrip("\n"),
             "#ifndef SLIP_STATUS_H", "#define SLIP_STATUS_H", "",
             "/** Return code of every runtime function: < 0 error (nothing changed), 0 OK, > 0 warning (success). */",
             "typedef enum slip_status {", entry(status.OK),
             "    /* warnings: success; one bit each, the bits of Python's slipest.models.estimator.Status */"]
    lines += [entry(w) for w in warnings]
    lines += ["    /* errors: the estimator state is unchanged */"]
    lines += [entry(e) for e in status.ERRORS]
    lines += ["} slip_status_t;", "",
              "/** Every warning bit (of slip_*_out_t::warnings). */",
              f"#define SLIP_WARNING_MASK {status.WARNING_MASK}u", "",
              "/** The warnings that mean \"held\" (slipest.models.status.HELD_BITS): stopped or unobservable by design. */",
              f"#define SLIP_HELD_BITS {status.HELD_BITS}u", "",
              "/** A Kalman step does not inform a slip the model says is observable when its variance after the",
              " *  update is above (1 - SLIP_UNINFORMED_REL) times P[i, i] + q_i dt (slipest.models.status.UNINFORMED_REL). */",
              f"#define SLIP_UNINFORMED_REL {status.UNINFORMED_REL!r}", "",
              "/** Number of warnings. */",
              f"#define SLIP_N_WARNINGS {len(status.WARNINGS)}", "",
              "/** The warnings, most severe first: a step returns the first one it raised (initialiser of a",
              " *  slip_status_t array of SLIP_N_WARNINGS). */",
              "#define SLIP_WARNINGS_BY_SEVERITY {" + ", ".join(c_name(w) for w in status.WARNINGS) + "}", "",
              "/** X macro over every status code, X(code), e.g. for a table of names. */",
              "#define SLIP_STATUS_LIST(X) " + " ".join(f"X({c_name(c)})" for c in codes), "",
              "#endif /* SLIP_STATUS_H */"]
    return "\n".join(lines) + "\n"
