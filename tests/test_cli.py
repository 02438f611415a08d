"""`slipest compare` end to end on a short scenario, and its handling of bad input."""

import csv
import subprocess
import sys

import pytest

from slipest import cli, compare


def run_cli(*args):
    return subprocess.run([sys.executable, "-m", "slipest", *args], capture_output=True, text=True)


def test_compare_end_to_end(tmp_path):
    out = tmp_path / "rep"
    r = run_cli("compare", "--scenario", "p001_radical_cornering", "--estimators", "ekf,ukf,smo,mhe",
                "--duration", "4", "--out", str(out))
    assert r.returncode == 0, r.stderr
    assert "p001_radical_cornering" in r.stdout and "RMSE" in r.stdout
    report = (out / "report.md").read_text()
    assert "## Paper 001" in report and "us/step" in report
    with open(out / "p001_radical_cornering.csv") as f:
        rows = list(csv.reader(f))
    header = rows[0]
    for col in ("t", "true_alpha", "ekf_alpha", "ukf_alpha", "smo_alpha", "mhe_alpha", "mhe_status"):
        assert col in header
    assert len(rows) - 1 == 201  # 4 s at 50 Hz, both ends
    png = (out / "p001_radical_cornering.png").read_bytes()
    assert png[:8] == b"\x89PNG\r\n\x1a\n" and len(png) > 10_000
    assert "100%" in r.stderr  # progress was shown


def test_compare_paper000_tables(tmp_path):
    r = run_cli("compare", "--scenario", "p000_2d", "--estimators", "ekf,smo", "--duration", "5",
                "--out", str(tmp_path / "r"))
    assert r.returncode == 0, r.stderr
    assert "rel %" in r.stdout and "0-10%" in r.stdout


@pytest.mark.parametrize("args,needle", [
    (["--scenario", "mars_rover"], "unknown scenario 'mars_rover'"),
    (["--estimators", "ekf,pf"], "unknown estimator 'pf'"),
    (["--noise", "pink"], "pink"),
    (["--scenario", "p000_linear", "--noise", "gnss"], "gnss"),
    (["--duration", "-1"], "duration"),
    (["--duration", "1e300"], "duration must be in (0, 3600] s, got 1e+300"),
    (["--seed", "-5"], "seed must be an integer from 0 to 2^63 - 1, got -5"),
])
def test_compare_bad_input_one_line_exit_2(tmp_path, args, needle):
    out = tmp_path / "rep"
    r = run_cli("compare", *args, "--out", str(out))
    assert r.returncode == 2
    lines = [ln for ln in r.stderr.splitlines() if ln.startswith("slipest: error")]
    assert len(lines) == 1 and needle in lines[0], r.stderr
    assert not out.exists()


def test_failure_midway_leaves_no_partial_report(tmp_path, monkeypatch):
    out = tmp_path / "rep"
    real = compare.build_estimator

    def flaky(name, scenario):
        if name == "smo":
            raise ValueError("smo exploded")
        return real(name, scenario)

    monkeypatch.setattr(compare, "build_estimator", flaky)
    rc = cli.main(["compare", "--scenario", "p001_radical_cornering", "--estimators", "ekf,smo",
                   "--duration", "1", "--out", str(out)])
    assert rc == 2
    assert not out.exists()
    assert not [p for p in tmp_path.iterdir() if p.name.startswith(".slipest-")]


def test_existing_foreign_folder_is_not_overwritten(tmp_path):
    out = tmp_path / "mine"
    out.mkdir()
    (out / "thesis.tex").write_text("precious")
    r = run_cli("compare", "--scenario", "p001_radical_cornering", "--estimators", "ekf", "--duration", "1",
                "--out", str(out))
    assert r.returncode == 2 and "not a slipest report folder" in r.stderr
    assert (out / "thesis.tex").read_text() == "precious"


# -- the terminal: version, scenarios, one-line errors, progress ------------------------------------------------------

def test_version():
    from importlib.metadata import version

    r = run_cli("--version")
    assert r.returncode == 0 and r.stdout.strip() == f"slipest {version('slipest')}"


def test_compare_lists_its_scenarios():
    from slipest.models import scenarios

    r = run_cli("compare", "--list-scenarios")
    assert r.returncode == 0, r.stderr
    lines = r.stdout.splitlines()
    assert [ln.split()[0] for ln in lines] == list(scenarios.ALL_SCENARIOS)
    assert "paper 000 linear rig" in lines[0] and "single_wheel" in lines[0] and "uniform5" in lines[0]
    help_text = " ".join(run_cli("compare", "--help").stdout.split())
    assert all(n in help_text for n in scenarios.ALL_SCENARIOS) and "--list-scenarios" in help_text


@pytest.mark.parametrize("args, line", [
    (["compare", "--scenarios", "all"], "slipest compare: error: unknown option --scenarios; did you mean --scenario?"),
    (["estimate", "x.csv", "--vehicle", "v.toml", "--backed", "c"],
     "slipest estimate: error: unknown option --backed; did you mean --backend?"),
    (["compare", "--duration", "x"], "slipest compare: error: argument --duration: invalid float value: 'x' "
                                     "(see slipest compare --help)"),
    (["compare", "--estimators", "ekf,ukf,ekf"],
     "slipest: error: estimator ekf given twice in 'ekf,ukf,ekf': name each estimator once"),
    (["compare", "--scenario", "p000_linear,p000_linear"],
     "slipest: error: scenario p000_linear given twice in 'p000_linear,p000_linear': name each scenario once"),
])
def test_bad_command_lines_give_one_line(args, line):
    r = run_cli(*args)
    assert r.returncode == 2 and r.stderr == line + "\n" and r.stdout == ""


def test_a_file_in_the_way_is_one_line_naming_it(tmp_path):
    (tmp_path / "afile").write_text("")
    for args in (["codegen", "--model", "single_wheel", "--precision", "double", "--out", str(tmp_path / "afile")],
                 ["simulate", "sim_rig", "--duration", "1", "--out", str(tmp_path / "afile" / "x")]):
        r = run_cli(*args)
        assert r.returncode == 2, r.stderr
        assert r.stderr.splitlines() == [f"slipest: error: {tmp_path / 'afile'}: a file is in the way: a folder is "
                                         "needed there (choose another --out or remove the file)"]
        assert "Errno" not in r.stderr
    r = run_cli("compare", "--scenario", "p000_linear", "--estimators", "ekf", "--out", str(tmp_path / "afile" / "r"))
    assert r.returncode == 2 and r.stderr.splitlines() == [  # before the run, not after it
        f"slipest: error: {tmp_path / 'afile'}: a file is in the way: a folder is needed there (choose another "
        "--out or remove the file)"]


def test_progress_counts_the_jobs_and_estimates_the_time_left():
    import io

    from slipest.report import Progress

    class Clock:
        t = 100.0

        def __call__(self):
            return self.t

    out, clock = io.StringIO(), Clock()
    p = Progress(out, total=4, clock=clock)
    p.start("a / ekf")
    clock.t += 10.0
    p(1, 1)                                   # job 1 of 4 done after 10 s: 30 s left
    p.start("a / ukf")
    clock.t += 5.0
    p(1, 2)                                   # 1.5 of 4 after 15 s: 25 s left
    lines = out.getvalue().splitlines()
    assert lines[1].startswith("  [1/4] a / ekf") and lines[1].endswith("100%  0:10 elapsed, about 0:30 left")
    assert lines[3].startswith("  [2/4] a / ukf") and lines[3].endswith(" 50%  0:15 elapsed, about 0:25 left")


def test_progress_counts_each_estimator_at_its_own_pace():
    import io

    from slipest.report import Progress

    class Clock:
        t = 0.0

        def __call__(self):
            return self.t

    out, clock = io.StringIO(), Clock()
    p = Progress(out, clock=clock, plan=["ekf", "mhe", "ekf", "mhe"])
    p.start("a / ekf")
    clock.t += 2.0
    p.start("a / mhe")
    clock.t += 10.0
    p(1, 2)            # the MHE half done in 10 s: 10 s more, then an EKF (2 s) and an MHE (20 s)
    clock.t += 10.0
    p(2, 2)
    p.start("b / ekf")
    clock.t += 1.0
    p(1, 4)            # this EKF at a quarter after 1 s: 3 s more at its pace, then the MHE's 20 s
    lines = out.getvalue().splitlines()
    assert lines[2].startswith("  [2/4] a / mhe") and lines[2].endswith(" 50%  0:12 elapsed, about 0:32 left")
    assert lines[5].startswith("  [3/4] b / ekf") and lines[5].endswith(" 25%  0:23 elapsed, about 0:23 left")


def test_runtime_path_names_the_runtime_sources():
    from slipest.codegen import runtime

    r = run_cli("runtime-path")
    assert r.returncode == 0 and r.stdout.strip() == str(runtime.RUNTIME_DIR)
    assert (runtime.RUNTIME_DIR / "CMakeLists.txt").is_file()
    r = run_cli("runtime-path", "--generated")
    assert r.returncode == 0 and (__import__("pathlib").Path(r.stdout.strip()) / "slip_model_types.h").is_file()
