"""slipest.codegen: generated/ is current, reproducible, compiles warning-free, and computes what the
CasADi Functions compute (double to 1e-12, float to 1e-4); user models and ``slipest codegen --check``.
"""

from __future__ import annotations

import os
import re
import shutil
import subprocess
import sys
import textwrap
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import casadi as ca
import numpy as np
import pytest

from slipest.codegen import ESTIMATORS, ctext
from slipest.codegen.generator import compare_files, generate_files, resolve_models, write_files
from slipest.models.estimator import DEFAULT_TUNING

REPO = Path(__file__).resolve().parents[1]
GENERATED = REPO / "generated"
REGENERATE = "slipest codegen --model all   (from the repository root, e.g. .venv/bin/slipest codegen --model all)"
PRECISIONS = ("double", "float")
CFLAGS = ["-std=c99", "-Wall", "-Wextra", "-Werror", "-pedantic", "-O2"]
# The float build must not compute in double anywhere (a double libm call or literal promotes).
CFLAGS_FLOAT = ["-Wdouble-promotion"]
COMPILERS = [c for c in ("gcc", "clang") if shutil.which(c)]
needs_cc = pytest.mark.skipif(not COMPILERS, reason="no C compiler (gcc/clang) installed")

UNICYCLE = '''
import dataclasses
import casadi as ca
from slipest.models import ModelSpec


@dataclasses.dataclass(frozen=True)
class Unicycle(ModelSpec):
    """A wheel of radius r driving at w (rad/s) with longitudinal slip i, turning at omega."""

    r: float = 0.1

    name = "unicycle"
    states = ("X", "Y", "theta", "i")
    inputs = ("w", "omega")
    measurements = ("X", "Y", "theta")
    slip_states = ("i",)
    angle_states = ("theta",)
    angle_measurements = ("theta",)
    slip_bounds = {"i": (-1.0, 0.95)}

    def dynamics(self, x, u):
        v = self.r * u[0] * (1 - x[3])
        return ca.vertcat(v * ca.cos(x[2]), v * ca.sin(x[2]), u[1], 0)

    def measurement(self, x, u):
        return x[:3]


tractor = Unicycle(r=0.2)
'''


def slipest_cmd() -> list[str]:
    exe = Path(sys.executable).with_name("slipest")
    return [str(exe)] if exe.exists() else [sys.executable, "-m", "slipest"]


def run_cli(*args, cwd=None, env=None):
    return subprocess.run(slipest_cmd() + ["codegen", *args], capture_output=True, text=True, cwd=cwd,
                          env=env, timeout=300)


#: A generated unit this large (the MHE's Gauss-Newton iteration is ~1 MB of straight-line C) takes
#: gcc -O2 ~25 s and clang -O2 ~8 min: the tests compile it with gcc -O0 (same warnings, same
#: numbers) and check it with clang -fsyntax-only.
LARGE_UNIT_BYTES = 300_000


def compile_all(sources: list[Path], out_dir: Path, compiler: str = "gcc", extra=()) -> list[Path | None]:
    """Compile each source to an object (in parallel); fail with the compiler's message. A large
    unit gets -O0 (gcc and others) or only -fsyntax-only (clang): its object is then None."""

    def one(src: Path):
        obj = out_dir / (src.stem + f".{Path(compiler).name}.o")
        flags = CFLAGS + (CFLAGS_FLOAT if src.stem.endswith("_f") else []) + list(extra)
        large = src.stat().st_size > LARGE_UNIT_BYTES
        if large and Path(compiler).name.startswith("clang"):
            cmd, obj = [compiler, *flags, "-fsyntax-only", str(src)], None
        else:
            cmd = [compiler, *flags, *(["-O0"] if large else []), "-c", str(src), "-o", str(obj)]
        r = subprocess.run(cmd[:1] + ["-I", str(src.parent)] + cmd[1:], capture_output=True, text=True)
        return src, obj, r

    with ThreadPoolExecutor(max_workers=max(2, os.cpu_count() or 2)) as pool:
        results = list(pool.map(one, sources))
    errors = [f"{compiler} {src.name}:\n{r.stderr[-3000:]}" for src, _, r in results if r.returncode or r.stderr]
    assert not errors, "\n".join(errors)
    return [obj for _, obj, _ in results]


@pytest.fixture(scope="session")
def fresh(tmp_path_factory):
    """All built-in models, both precisions, generated now into a temporary folder."""
    out = tmp_path_factory.mktemp("generated")
    targets = resolve_models("all")
    files = generate_files(targets, PRECISIONS)
    write_files(files, out, targets)
    return out, files, targets


@pytest.fixture(scope="session")
def objects(fresh, tmp_path_factory):
    """Every fresh .c compiled once per compiler (warnings are errors): {compiler: {stem: object}}."""
    out, files, _ = fresh
    sources = sorted(out / n for n in files if n.endswith(".c"))
    cache: dict[str, dict[str, Path]] = {}

    def get(compiler: str) -> dict[str, Path]:
        if compiler not in cache:
            objs = compile_all(sources, tmp_path_factory.mktemp(f"obj-{compiler}"), compiler)
            cache[compiler] = {src.stem: obj for src, obj in zip(sources, objs)}
        return cache[compiler]

    return get


# -- (a) staleness, (b) reproducibility, (c) banners -------------------------------------------------
def test_generated_folder_is_current(fresh):
    _, files, targets = fresh
    differ, diff = compare_files(files, GENERATED, targets)
    if differ:
        pytest.fail(f"generated/ is stale: {len(differ)} file(s) differ from a fresh generation "
                    f"({', '.join(differ)}).\n{diff}\nRegenerate with: {REGENERATE}", pytrace=False)


def test_generation_is_reproducible(fresh):
    """A second generation, in another process with another hash seed (through ``--check``, which
    compares byte for byte), equals the first: nothing depends on the run."""
    out, files, targets = fresh
    env = dict(os.environ, PYTHONHASHSEED="12345")
    r = run_cli("--model", "all", "--out", str(out), "--check", env=env)
    assert r.returncode == 0, r.stdout + r.stderr
    assert "up to date" in r.stdout


def test_every_file_has_the_banner(fresh):
    out, files, targets = fresh
    by_name = {t.name: t for t in targets}
    assert "slip_model_types.h" in files
    for name, text in files.items():
        head = text[:1500]
        assert head.startswith("/*\n * slipest generated code: DO NOT EDIT"), name
        assert f"casadi {ca.__version__}" in head, name
        assert "regenerate: slipest codegen --model" in head, name
        m = re.search(r"^ \* model: +(\S+)", head, re.M)
        assert m, name
        if name != "slip_model_types.h":
            t = by_name[m.group(1)]
            assert name.startswith(t.prefix + "_"), name
            assert f"spec hash:  {t.model.spec_hash}" in head, name
            assert re.search(r"^ \* estimator: +\S", head, re.M), name
        # Nothing that changes between machines or runs.
        assert not re.search(r"\d{4}-\d\d-\d\d|\d\d:\d\d:\d\d", text), f"{name}: looks like a timestamp"
        for path in (str(REPO), str(out), "/tmp/", "/home/", os.path.expanduser("~") + "/"):
            assert path not in text, f"{name}: contains the path {path}"
        assert text.endswith("\n") and not re.search(r"[ \t]+$", text, re.M), f"{name}: trailing whitespace"


# -- (d) compiles, float build without double math -------------------------------------------------
def test_float_files_call_no_double_math(fresh):
    out, files, _ = fresh
    float_sources = [n for n in files if n.endswith("_f.c")]
    assert float_sources
    for name in float_sources:
        assert ctext.double_math_calls(files[name]) == [], name
        assert ctext.double_literals(files[name]) == [], name
        assert "sinf(" in files[name] or "cosf(" in files[name] or "model" in name, name


@needs_cc
@pytest.mark.parametrize("compiler", COMPILERS)
def test_every_file_compiles(objects, compiler):
    assert objects(compiler)


@needs_cc
def test_models_link_together_and_descriptors_are_right(fresh, objects, tmp_path):
    out, files, targets = fresh
    compiler = COMPILERS[0]
    objs = list(objects(compiler).values())
    # All models, both precisions, in one program: no symbol clashes, headers usable together.
    includes = "".join(f'#include "{t.prefix}_model.h"\n' for t in targets)
    prints = []
    for t in targets:
        for s in ("d", "f"):
            d = f"{t.prefix}_model_{s}"
            prints.append(f'    show_{s}(&{d});')
    main = tmp_path / "main.c"
    main.write_text(textwrap.dedent("""\
        #include <stdio.h>
        %s
        #define SHOW(S) static void show_##S(const slip_model_##S##_t *m) { \\
            int32_t i; \\
            printf("%%s %%s %%d %%d %%d %%d", m->name, m->spec_hash, (int)m->nx, (int)m->nu, (int)m->nz, \\
                   (int)m->n_slip); \\
            for (i = 0; i < m->n_slip; ++i) printf(" %%d", (int)m->slip_index[i]); \\
            printf(" %%s %%d", m->state_names[m->nx - 1], m->has_default_tuning); \\
            if (m->has_default_tuning) printf(" %%.9g", (double)m->q[m->nx - 1]); \\
            for (i = 0; i < m->n_functions; ++i) printf(" %%s:%%d:%%d", m->functions[i].name, \\
                   (int)m->functions[i].n_in, (int)m->functions[i].numel_in[1]); \\
            printf("\\n"); }
        SHOW(d)
        SHOW(f)
        int main(void) {
        %s
            return 0;
        }
        """) % (includes, "\n".join(prints)))
    exe = tmp_path / "main"
    r = subprocess.run([compiler, *CFLAGS, "-I", str(out), str(main), *map(str, objs), "-lm", "-o", str(exe)],
                       capture_output=True, text=True)
    assert r.returncode == 0 and not r.stderr, r.stderr
    lines = subprocess.run([str(exe)], capture_output=True, text=True, check=True).stdout.splitlines()
    assert len(lines) == 2 * len(targets)
    for t, pair in zip(targets, zip(lines[0::2], lines[1::2])):
        m = t.model
        want = [m.name, m.spec_hash, str(m.nx), str(m.nu), str(m.nz), str(len(m.slip_index)),
                *map(str, m.slip_index), m.states[-1], "1"]
        q = DEFAULT_TUNING[m.name].q[-1]
        for line in pair:
            got = line.split()
            assert got[:len(want)] == want, line
            assert float(got[len(want)]) == pytest.approx(q, rel=1e-6)
            fns = [f"{fn}" for e in ESTIMATORS for fn in e.functions]
            assert [g.split(":")[0] for g in got[len(want) + 1:]] == fns


ARM_CC = shutil.which("arm-none-eabi-gcc")
ARM_FLAGS = ["-mcpu=cortex-m4", "-mthumb", "-mfpu=fpv4-sp-d16", "-mfloat-abi=hard"]


@pytest.mark.skipif(not ARM_CC or not shutil.which("arm-none-eabi-nm"), reason="no arm-none-eabi-gcc")
def test_float_build_needs_no_double_on_cortex_m4f(fresh, tmp_path):
    """On a single-precision FPU a double op links a soft-float helper (__aeabi_d*) and a double libm
    call links sin/cos...: the float objects must need neither."""
    out, files, _ = fresh
    sources = sorted(out / n for n in files if n.endswith("_f.c"))
    objs = compile_all(sources, tmp_path, ARM_CC, extra=ARM_FLAGS)
    double_libm = set(ctext.MATH_FUNCTIONS)
    for src, obj in zip(sources, objs):  # (a large unit is compiled at -O0: still no soft double)
        r = subprocess.run(["arm-none-eabi-nm", "-u", str(obj)], capture_output=True, text=True, check=True)
        undefined = {line.split()[-1] for line in r.stdout.splitlines() if line.strip()}
        bad = sorted(u for u in undefined if u.startswith("__aeabi_d") or u in double_libm)
        assert not bad, f"{src.name} needs double arithmetic on a Cortex-M4F: {bad}"


# -- (e) numbers: generated C vs the CasADi Function ------------------------------------------------
def _random_state(model, rng) -> np.ndarray:
    x = np.zeros(model.nx)
    x[:3] = rng.uniform([-5, -5, -3], [5, 5, 3])
    x[3:] = rng.uniform(-0.3, 0.3, model.nx - 3)
    return x


def _random_input(model, rng) -> np.ndarray:
    return rng.uniform(0.2, 3.0, model.nu) * rng.choice([-1, 1], model.nu)  # rad/s or m/s, rad


def _mask(model, k, n_cases) -> np.ndarray:
    mask = np.ones(model.nz)
    if k == n_cases - 1:
        mask[0] = 0  # one case with a missing measurement
    return mask


def kalman_inputs(model, functions, rng, n_cases=6) -> list[list[np.ndarray]]:
    """Plausible random inputs of a Kalman step (x, P, u, z, mask, dt, q, r)."""
    t = DEFAULT_TUNING[model.name]
    cases = []
    for k in range(n_cases):
        x = _random_state(model, rng)
        A = rng.normal(size=(model.nx, model.nx)) * 0.05
        u = _random_input(model, rng)
        z = np.asarray(model.h(x, u)).reshape(-1) + rng.normal(0, 0.05, model.nz)
        cases.append([x, A @ A.T + t.p0, u, z, _mask(model, k, n_cases), np.array([rng.uniform(0.005, 0.1)]),
                      t.q, t.r])
    return cases


def smo_init_inputs(model, functions, rng, n_cases=4):
    cases = []
    for k in range(n_cases):
        x0 = _random_state(model, rng)
        z0 = np.asarray(model.h(x0, _random_input(model, rng))).reshape(-1)
        cases.append([x0, z0, _mask(model, k, n_cases)])
    return cases


def smo_step_inputs(model, functions, rng, n_cases=6):
    """An observer state from smo_init, then one step with the default gains and filter."""
    from slipest.codegen.registry import SMO_LPF_DT
    from slipest.models.smo import SMO

    runner = SMO(model)
    cases = []
    for k in range(n_cases):
        x0 = _random_state(model, rng)
        u = _random_input(model, rng)
        z0 = np.asarray(model.h(x0, u)).reshape(-1)
        xo = np.asarray(functions["smo_init"](x0, z0, np.ones(model.nz)).full()).reshape(-1)
        z = z0 + rng.normal(0, 0.01, model.nz)
        cases.append([xo, u, z, _mask(model, k, n_cases), np.array([SMO_LPF_DT]), runner.gains_vector,
                      runner.lpf_coefficients(SMO_LPF_DT)])
    return cases


#: Inputs for the numeric check of every generated function: a new estimator needs an entry here
#: (test_every_generated_function_has_a_numeric_check).
NUMERIC_INPUTS = {"ekf_step": kalman_inputs, "ukf_step": kalman_inputs, "smo_init": smo_init_inputs,
                  "smo_step": smo_step_inputs}
FLOAT_RTOL = 1e-4
#: Float outputs with a known larger rounding: the SMO's measured-rate proxies difference two
#: positions of a few metres over dt (float keeps ~1e-6 m of them).
FLOAT_RTOL_OUTPUT = {("smo_step", "bound"): 2e-3}
NUMERIC_CASES = [(e, fn, m) for e in ESTIMATORS for fn in e.functions for m in ("skid_steer", "single_wheel")]


def test_every_generated_function_has_a_numeric_check():
    missing = [fn for e in ESTIMATORS for fn in e.functions if fn not in NUMERIC_INPUTS]
    assert not missing, f"add input generators to NUMERIC_INPUTS for {missing}"


def c_driver(header: str, cname: str, precision: str, cases, numel_in, numel_out) -> str:
    """A C program calling ``cname`` on every case and printing all outputs, one value a line."""
    real = "double" if precision == "double" else "float"
    lit = ctext.c_double if precision == "double" else ctext.c_float
    ins = []
    for i, n in enumerate(numel_in):
        rows = ",\n    ".join("{" + ", ".join(lit(v) for v in np.asarray(c[i]).reshape(-1, order="F")) + "}"
                              for c in cases)
        ins.append(f"static const {real} in{i}[{len(cases)}][{n}] = {{\n    {rows}}};")
    outs = "\n".join(f"    static {real} out{j}[{n}];" for j, n in enumerate(numel_out))
    set_arg = "\n".join(f"        arg[{i}] = in{i}[k];" for i in range(len(numel_in)))
    set_res = "\n".join(f"        res[{j}] = out{j};" for j in range(len(numel_out)))
    fmt = "%.17g" if real == "double" else "%.9g"
    prints = "\n".join(f"        for (i = 0; i < {n}; ++i) printf(\"{fmt}\\n\", (double)out{j}[i]);"
                       for j, n in enumerate(numel_out))
    return f"""#include <stdio.h>
#include "{header}"
{chr(10).join(ins)}
int main(void) {{
    const {real} *arg[{cname}_SZ_ARG];
    {real} *res[{cname}_SZ_RES];
    int32_t iw[{cname}_SZ_IW + 1];
    {real} w[{cname}_SZ_W + 1];
{outs}
    int k, i;
    for (k = 0; k < {len(cases)}; ++k) {{
{set_arg}
{set_res}
        if ({cname}(arg, res, iw, w, 0) != 0) return 2;
{prints}
    }}
    return 0;
}}
"""


@needs_cc
@pytest.mark.parametrize("est,fn_name,model_name", NUMERIC_CASES,
                         ids=[f"{fn}-{m}" for _, fn, m in NUMERIC_CASES])
def test_generated_function_matches_casadi(fresh, objects, tmp_path, est, fn_name, model_name):
    """The generated C (called by its C name) against the CasADi Function on the same inputs:
    double to 1e-12 and float to 1e-4 of each output's largest magnitude."""
    out, files, targets = fresh
    target = next(t for t in targets if t.name == model_name)
    functions = est.build(target.model)
    if functions is None:
        pytest.skip(f"no {est.name} for {model_name}")
    f = functions[fn_name]
    cases = NUMERIC_INPUTS[fn_name](target.model, functions, np.random.default_rng(2024))
    numel_in = [f.numel_in(i) for i in range(f.n_in())]
    numel_out = [f.numel_out(i) for i in range(f.n_out())]
    expected = [[np.asarray(o.full()).reshape(-1, order="F") for o in f.call([ca.DM(a) for a in c])] for c in cases]
    for c in expected:
        assert all(np.all(np.isfinite(o)) for o in c)
    for precision in PRECISIONS:
        s = precision[0]
        unit = f"{target.prefix}_{est.name}_{s}"
        drv = tmp_path / f"drv_{s}.c"
        drv.write_text(c_driver(unit + ".h", f"{target.prefix}_{fn_name}_{s}", precision, cases, numel_in,
                                numel_out))
        exe = tmp_path / f"drv_{s}"
        r = subprocess.run([COMPILERS[0], *CFLAGS, "-I", str(out), str(drv), str(objects(COMPILERS[0])[unit]),
                            "-lm", "-o", str(exe)], capture_output=True, text=True)
        assert r.returncode == 0 and not r.stderr, r.stderr
        run = subprocess.run([str(exe)], capture_output=True, text=True)
        assert run.returncode == 0, f"driver exit {run.returncode}"
        got = np.array([float(v) for v in run.stdout.split()])
        pos, worst = 0, 0.0
        for k, case in enumerate(expected):
            for j, want in enumerate(case):
                c = got[pos:pos + want.size]
                pos += want.size
                scale = max(np.max(np.abs(want)), 1e-300)
                err = np.max(np.abs(c - want)) / scale
                worst = max(worst, err)
                rtol = 1e-12 if precision == "double" else FLOAT_RTOL_OUTPUT.get((fn_name, f.name_out(j)),
                                                                                 FLOAT_RTOL)
                assert err <= rtol, (f"{model_name} {fn_name} {precision}: case {k} output {f.name_out(j)}: "
                                     f"max |C - casadi| / max|casadi| = {err:.3g} > {rtol:g}")
        assert pos == got.size
        print(f"{model_name} {fn_name} {precision}: worst relative error {worst:.3g}")


# -- (f) a user's model from a module path ----------------------------------------------------------
@needs_cc
def test_user_model_from_module_path(tmp_path):
    (tmp_path / "unicycle_spec.py").write_text(UNICYCLE)
    r = run_cli("--model", "unicycle_spec:tractor", "--out", "gen", "--precision", "both", cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    gen = tmp_path / "gen"
    names = sorted(p.name for p in gen.iterdir())
    assert "slip_unicycle_model.h" in names and "slip_unicycle_ekf_f.c" in names and "slip_model_types.h" in names
    header = (gen / "slip_unicycle_model.h").read_text()
    assert "#define SLIP_UNICYCLE_NX 4" in header and "#define SLIP_UNICYCLE_HAS_DEFAULT_TUNING 0" in header
    assert "regenerate: slipest codegen --model unicycle_spec:tractor --out DIR" in header
    assert "r=0.2" in header
    assert not any(n.startswith("slip_unicycle_smo") for n in names)  # no SMO for this model
    assert ".smo_step = NULL" in (gen / "slip_unicycle_model_d.c").read_text()
    compile_all(sorted(gen.glob("*.c")), tmp_path, COMPILERS[0])
    # The class form works too (default parameters), and gives another hash.
    sys.path.insert(0, str(tmp_path))
    try:
        (by_class,) = resolve_models("unicycle_spec:Unicycle")
        (by_instance,) = resolve_models("unicycle_spec:tractor")
    finally:
        sys.path.remove(str(tmp_path))
        sys.modules.pop("unicycle_spec", None)
    assert by_class.model.spec.r == 0.1 and by_class.model.spec_hash != by_instance.model.spec_hash


# -- (g) --check and user errors ---------------------------------------------------------------------
def test_check_reports_an_edited_folder(fresh, tmp_path):
    """``--check`` exits 1 with a unified diff and the command that regenerates (exit 0 when clean:
    test_generation_is_reproducible)."""
    out, files, _ = fresh
    copy = tmp_path / "copy"
    shutil.copytree(out, copy)
    victim = copy / "slip_skid_steer_ekf_d.c"
    victim.write_text(victim.read_text().replace("a002=", "a002= 1 +", 1))
    (copy / "slip_single_wheel_model_f.c").unlink()
    r = run_cli("--model", "all", "--out", str(copy), "--check")
    assert r.returncode == 1, r.stdout + r.stderr
    assert f"--- {copy}/slip_skid_steer_ekf_d.c" in r.stdout
    assert "+  a002=" in r.stdout and "-  a002= 1 +" in r.stdout
    assert "slip_single_wheel_model_f.c" in r.stdout
    assert f"slipest codegen --model all --out {copy}" in r.stdout
    assert len(r.stdout.splitlines()) < 400


@pytest.mark.parametrize("bad", ["no_such_model", "no_such_module:x", "slipest.models:get_model",
                                 "slipest.models:NoSuchAttr"])
def test_bad_model_is_one_line_exit_2(tmp_path, bad):
    r = run_cli("--model", bad, "--out", str(tmp_path / "x"))
    assert r.returncode == 2
    assert r.stderr.startswith("slipest: error: ") and len(r.stderr.strip().splitlines()) == 1, r.stderr
    assert not (tmp_path / "x").exists()


# -- the text rewrites themselves --------------------------------------------------------------------
def test_float_mapping_rewrites_only_code_calls():
    src = textwrap.dedent("""\
        /* sin(x) in a comment stays, 1.5 too */
        a = sin(b) + casadi_sin(c) + my_cos(d) + cos (e) + atan2(f, g);
        h = fabs(x)*2.5e-01 + 1. + .5 + 1e-3 + 3 + 1e300 + 2.0f + w[1];
        s = "sqrt(1.0)";
        t = sqrtf(u) + pow(v, 2.);
        #if __STDC_VERSION__ < 199901L
        """)
    got = ctext.float_math(src)
    assert "/* sin(x) in a comment stays, 1.5 too */" in got
    assert "a = sinf(b) + casadi_sin(c) + my_cos(d) + cosf (e) + atan2f(f, g);" in got
    assert "h = fabsf(x)*2.5e-01f + 1.f + .5f + 1e-3f + 3 + 1e300 + 2.0f + w[1];" in got
    assert 's = "sqrt(1.0)";' in got
    assert "t = sqrtf(u) + powf(v, 2.f);" in got
    assert "199901L" in got
    assert ctext.double_math_calls(got) == []
    assert ctext.double_math_calls(src) == ["sin", "cos", "atan2", "fabs", "pow"]


def test_void_unused_params():
    src = "static int f(const double** arg, double** res, int* iw, double* w, int mem) {\n  res[0][0]=arg[0][0];\n" \
          "  return 0;\n}\nvoid g_release(int mem) {\n}\nint h(void) { return 1; }\n"
    got = ctext.void_unused_params(src)
    assert "{\n  (void)iw; (void)w; (void)mem;\n  res[0][0]" in got
    assert "void g_release(int mem) {\n  (void)mem;\n}" in got
    assert "int h(void) { return 1; }" in got
