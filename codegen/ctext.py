"""Text post-processing of the C that CasADi emits (pure string functions, no casadi here).

Everything here is deterministic and works on code only: a small scanner splits a C text into code,
comments, string and character literals, and the rewrites apply to the code parts, so a name inside
a comment (``/* ekf_step:(x[6],...) */``) or a string (``"x"``) is never touched.

- :func:`float_math`: the float build. CasADi writes ``casadi_real`` as ``float`` but still calls
  the double libm (``sin(x)``, ``fabs(x)``, ...) and writes double literals (``5.0e-01``); each
  call of a C99 <math.h> function, an identifier followed by ``(`` and not part of a longer
  identifier, becomes its float form: slipest's own (``slip_sinf(x)``, :data:`SLIP_MATH_F`) for the
  functions that newlib implements slowly and bulkily on a Cortex-M4F, libm's (``fabsf(x)``,
  ``sqrtf(x)``: single instructions there) for the rest; and each floating literal whose value is
  zero or a normal float gets the ``f`` suffix (out-of-range literals are left as they are).
- :func:`void_unused_params`: CasADi's functions take ``(arg, res, iw, w, mem)`` whether they use
  them or not, which ``-Wextra`` (unused-parameter) rejects; add ``(void)name;`` for each parameter a
  function body never mentions.
- :func:`drop_null_checks`: CasADi guards every element access with a NULL test of its argument or
  result pointer (``arg[0]? arg[0][3] : 0``, ``if (res[1]!=0) res[1][4]=a7;``) so that a caller may
  skip an input (read as 0) or an output. The slipest runtime always passes every pointer, and on a
  Cortex-M4 each guard is a load, a compare and a branch per element (a third of the EKF step's
  instructions); the generated functions therefore require every ``arg[i]`` and ``res[i]`` non-NULL.
- :func:`sincos_pairs`: the float build. Where a generated function takes ``slip_sinf`` and
  ``slip_cosf`` of one variable (a heading's rotation), one ``slip_sincosf`` call gives both (one
  range reduction instead of two; the same bits, runtime_c/tests/test_math_f.c).
- :func:`double_math_calls`: the double math calls left in a text (the float build's test).
"""

from __future__ import annotations

import re

#: C99 <math.h> functions taking or returning double that have a float form with an ``f`` suffix.
MATH_FUNCTIONS = (
    "acos", "acosh", "asin", "asinh", "atan", "atan2", "atanh", "cbrt", "ceil", "copysign", "cos",
    "cosh", "erf", "erfc", "exp", "exp2", "expm1", "fabs", "fdim", "floor", "fma", "fmax", "fmin",
    "fmod", "frexp", "hypot", "ilogb", "ldexp", "lgamma", "llrint", "llround", "log", "log10",
    "log1p", "log2", "logb", "lrint", "lround", "modf", "nan", "nearbyint", "nextafter",
    "nexttoward", "pow", "remainder", "remquo", "rint", "round", "scalbln", "scalbn", "sin", "sinh",
    "sqrt", "tan", "tanh", "tgamma", "trunc",
)

#: The header of slipest's float math (codegen/c/slip_math_f.h, written into every generated folder
#: with a float build) and the <math.h> functions it replaces in the float build: sin/cos/tan/atan/
#: atan2 (newlib's put 5.8 kB of fdlibm Payne-Hanek reduction into the Cortex-M4F firmware example and
#: may differ from the host's glibc in the last bit), floor/ceil/fmin/fmax (calls in newlib; inline
#: selects here).
MATH_F_HEADER = "slip_math_f.h"
SLIP_MATH_F = {name: f"slip_{name}f" for name in
               ("sin", "cos", "tan", "atan", "atan2", "floor", "ceil", "fmin", "fmax")}

_MATH_CALL = re.compile(r"(?<![\w.])(" + "|".join(sorted(MATH_FUNCTIONS, key=len, reverse=True)) + r")(\s*\()")
# A C floating literal without suffix: 1.  1.5  .5  1.5e-3  1e-3  1.e+2 (not part of an identifier
# or of another number, not already suffixed).
_FLOAT_LITERAL = re.compile(
    r"(?<![\w.])((?:\d+\.\d*|\.\d+)(?:[eE][+-]?\d+)?|\d+[eE][+-]?\d+)(?![\w.])")
FLT_MAX = 3.4028234663852886e38
FLT_MIN = 1.1754943508222875e-38


def split_c(text: str) -> list[tuple[str, str]]:
    """Split C text into ``(kind, piece)`` with kind ``code``, ``comment``, ``string`` or ``char``.

    Joining the pieces gives the text back unchanged.
    """
    out: list[tuple[str, str]] = []
    i, n, start = 0, len(text), 0

    def flush(kind_end: int):
        if kind_end > start:
            out.append(("code", text[start:kind_end]))

    while i < n:
        c = text[i]
        if c == "/" and text.startswith("/*", i):
            j = text.find("*/", i + 2)
            j = n if j < 0 else j + 2
            kind = "comment"
        elif c == "/" and text.startswith("//", i):
            j = text.find("\n", i)
            j = n if j < 0 else j
            kind = "comment"
        elif c in "\"'":
            j = i + 1
            while j < n and text[j] != c:
                if text[j] == "\\":
                    j += 1
                elif text[j] == "\n":
                    break
                j += 1
            j = min(j + 1, n)
            kind = "string" if c == '"' else "char"
        else:
            i += 1
            continue
        flush(i)
        out.append((kind, text[i:j]))
        i = start = j
    flush(n)
    return out


def map_code(text: str, fn) -> str:
    """Apply ``fn`` to the code parts of a C text, leaving comments and literals alone."""
    return "".join(fn(piece) if kind == "code" else piece for kind, piece in split_c(text))


def code_only(text: str) -> str:
    """The code parts of a C text, comments and literals blanked (same length, newlines kept)."""
    return "".join(piece if kind == "code" else re.sub(r"[^\n]", " ", piece) for kind, piece in split_c(text))


def _suffix_literal(m: re.Match) -> str:
    lit = m.group(1)
    v = abs(float(lit))
    if v == 0.0 or FLT_MIN <= v <= FLT_MAX:
        return lit + "f"
    return lit


def float_math(text: str) -> str:
    """The float build's rewrite: float math calls and float literals (see the module docstring).
    When a call became a ``slip_*f`` one, ``#include "slip_math_f.h"`` follows ``#include <math.h>``."""
    used = []

    def call(m: re.Match) -> str:
        name = SLIP_MATH_F.get(m.group(1))
        if name is None:
            return m.group(1) + "f" + m.group(2)
        used.append(name)
        return name + m.group(2)

    def fix(code: str) -> str:
        code = _MATH_CALL.sub(call, code)
        return _FLOAT_LITERAL.sub(_suffix_literal, code)

    text = map_code(text, fix)
    inc = "#include <math.h>\n"
    if used and inc in text:
        text = text.replace(inc, inc + f'#include "{MATH_F_HEADER}"\n', 1)
    return sincos_pairs(text)


_TRIG_CALL = re.compile(r"^(\s*)(\w+)=slip_(sin|cos)f\((\w+)\);$")
_ASSIGNS = re.compile(r"^\s*(\w+)=")
_FUNC_OPEN = re.compile(r"^[A-Za-z_][^;]*\)\s*\{$")


def sincos_pairs(text: str) -> str:
    """One ``slip_sincosf`` for each ``slip_sinf(v)`` and ``slip_cosf(v)`` pair of a function body (the
    CasADi statement form ``a1=slip_cosf(a0);``): the first of the two becomes ``slip_sc0=slip_sincosf(a0);
    a1=slip_sc0.c;``, the second ``a2=slip_sc0.s;``; paired only while ``v`` is not assigned between them
    and within straight-line code (no brace between them); ``slip_sincosf_t slip_sc0, ...;`` is declared
    at the top of that function's body."""
    lines = text.split("\n")
    used: set[int] = set()
    repl: dict[int, str] = {}
    temps: dict[int, int] = {}  # function header line -> temporaries declared
    func = None
    for i, line in enumerate(lines):
        if _FUNC_OPEN.match(line):
            func = i
            continue
        if line.startswith("}"):
            func = None
        m = _TRIG_CALL.match(line)
        if func is None or m is None or i in used or m.group(2) == m.group(4):
            continue
        indent, target, kind, var = m.groups()
        for j in range(i + 1, len(lines)):
            other = lines[j]
            if "{" in other or "}" in other:
                break
            mj = _TRIG_CALL.match(other)
            if mj and mj.group(4) == var and mj.group(3) != kind and j not in used:
                k = temps.get(func, 0)
                temps[func] = k + 1
                t = f"slip_sc{k}"
                repl[i] = f"{indent}{t}=slip_sincosf({var}); {target}={t}.{kind[0]};"
                repl[j] = f"{mj.group(1)}{mj.group(2)}={t}.{mj.group(3)[0]};"
                used.update((i, j))
                break
            ma = _ASSIGNS.match(other)
            if ma and ma.group(1) == var:
                break
    if not repl:
        return text
    out = []
    for i, line in enumerate(lines):
        out.append(repl.get(i, line))
        if i in temps:
            out.append("  slip_sincosf_t " + ", ".join(f"slip_sc{k}" for k in range(temps[i])) + ";")
    return "\n".join(out)


_RES_WRITE = re.compile(r"^\s*res\[(\d+)\]\[(\d+)\]=(\w+);$")
_ZERO_ASSIGN = re.compile(r"^\s*(\w+)=(?:0\.|0\.f|0\.0+e\+00f?);$")


def drop_zero_writes(text: str, cname: str, outputs: dict[int, tuple[int, bool]]) -> tuple[str, int]:
    """In generated function ``cname`` (the body under its ``/* cname:(...) */`` comment), the statements
    ``res[k][i]=a;`` of an output k in ``outputs`` that store a variable holding the literal 0 there (its
    last assignment in the straight-line body is ``a=0.;``) removed: the caller keeps those entries zero
    (``outputs[k] = (rows, keep_diagonal)``: a square output's diagonal entries are still written when
    keep_diagonal). Returns the text and the number of statements removed."""
    head = f"/* {cname}:("
    start = text.find(head)
    if start < 0:
        raise ValueError(f"drop_zero_writes: no function {cname} in the generated C")
    open_pos = text.index("{", text.index("\n", start))
    end = _matching_brace(text, open_pos)
    body = text[open_pos:end].split("\n")
    zero: set[str] = set()
    out, dropped = [], 0
    for line in body:
        if "{" in line[1:] or "}" in line:
            raise ValueError(f"drop_zero_writes: {cname} is not straight-line code")
        m = _RES_WRITE.match(line)
        if m and int(m.group(1)) in outputs and m.group(3) in zero:
            rows, keep_diag = outputs[int(m.group(1))]
            i = int(m.group(2))
            if not (keep_diag and i % rows == i // rows):
                dropped += 1
                continue
        for stmt in line.split(";"):  # e.g. "slip_sc0=slip_sincosf(a16); a17=slip_sc0.c;"
            a = _ASSIGNS.match(stmt)
            if a:
                (zero.add if _ZERO_ASSIGN.match(stmt + ";") else zero.discard)(a.group(1))
        out.append(line)
    return text[:open_pos] + "\n".join(out) + text[end:], dropped


_ARG_GUARD = re.compile(r"\barg\[(\d+)\]\? arg\[\1\]\[(\d+)\] : 0\b")
_RES_GUARD = re.compile(r"\bif \(res\[(\d+)\]!=0\) (res\[\1\]\[\d+\]=)")


def drop_null_checks(text: str) -> str:
    """Remove CasADi's per-element NULL guards of ``arg[i]`` and ``res[i]`` (see the module docstring)."""

    def fix(code: str) -> str:
        return _RES_GUARD.sub(r"\2", _ARG_GUARD.sub(r"arg[\1][\2]", code))

    return map_code(text, fix)


def null_checks(text: str) -> list[str]:
    """NULL tests of ``arg[i]`` / ``res[i]`` left in the code of a C text (the generator's check)."""
    return re.findall(r"\b(?:arg|res)\[\d+\]\s*(?:\?|!=\s*0)", code_only(text))


def double_math_calls(text: str) -> list[str]:
    """The calls of double <math.h> functions left in the code of a C text (names, in order)."""
    return [m.group(1) for m in _MATH_CALL.finditer(code_only(text))]


def double_literals(text: str) -> list[str]:
    """Floating literals without a suffix left in the code of a C text."""
    return [m.group(1) for m in _FLOAT_LITERAL.finditer(code_only(text))]


# A function definition at column 0: return type, name, parameter list, opening brace.
_FUNC_DEF = re.compile(r"^(?!#)(?:[A-Za-z_][\w]*[\s\*]+)+?([A-Za-z_]\w*)\(([^;{}()]*)\)\s*\{", re.M)
_KEYWORDS = {"if", "for", "while", "switch", "return", "sizeof", "else", "do"}


def _matching_brace(code: str, open_pos: int) -> int:
    depth = 0
    for k in range(open_pos, len(code)):
        if code[k] == "{":
            depth += 1
        elif code[k] == "}":
            depth -= 1
            if depth == 0:
                return k
    raise ValueError("unbalanced braces in generated C")


def void_unused_params(text: str) -> str:
    """Add ``(void)p;`` at the top of every function body that never uses its parameter ``p``."""
    code = code_only(text)  # same length as text: positions carry over
    inserts: list[tuple[int, str]] = []
    for m in _FUNC_DEF.finditer(code):
        if m.group(1) in _KEYWORDS:
            continue
        open_pos = m.end() - 1
        close_pos = _matching_brace(code, open_pos)
        body = code[open_pos + 1:close_pos]
        unused = []
        for param in m.group(2).split(","):
            words = re.findall(r"[A-Za-z_]\w*", param)
            if not words or words == ["void"]:
                continue
            name = words[-1]
            if not re.search(r"(?<![\w])" + re.escape(name) + r"(?![\w])", body):
                unused.append(name)
        if unused:
            inserts.append((open_pos + 1, "\n  " + " ".join(f"(void){p};" for p in unused)))
    for pos, s in reversed(inserts):
        text = text[:pos] + s + text[pos:]
    return text


def c_string(s: str) -> str:
    """A C string literal for ``s`` (ASCII; other characters as octal escapes)."""
    out = []
    for ch in s:
        if ch in '"\\':
            out.append("\\" + ch)
        elif 32 <= ord(ch) < 127:
            out.append(ch)
        else:
            out.extend(f"\\{b:03o}" for b in ch.encode())
    return '"' + "".join(out) + '"'


def c_double(v: float) -> str:
    """A C double literal that reads back as exactly ``v`` (infinities as <math.h>'s HUGE_VAL, a
    double: INFINITY is a float and would trip -Wdouble-promotion)."""
    v = float(v)
    if v != v:
        return "(double)NAN"
    if v in (float("inf"), float("-inf")):
        return "HUGE_VAL" if v > 0 else "-HUGE_VAL"
    r = repr(v)
    if "e" not in r and "." not in r:
        r += ".0"
    return r


def c_float(v: float) -> str:
    """A C float literal for ``v`` (rounded to float by the compiler)."""
    v = float(v)
    if v != v:
        return "NAN"
    if v in (float("inf"), float("-inf")):
        return "HUGE_VALF" if v > 0 else "-HUGE_VALF"
    return c_double(v) + "f"


def comment_block(lines: list[str]) -> str:
    """A ``/* ... */`` block, one line each; ``*/`` inside a line is broken up."""
    body = "".join(" * " + line.replace("*/", "* /").rstrip() + "\n" if line else " *\n" for line in lines)
    return "/*\n" + body + " */\n"
