"""Outputs written whole or not at all: the report folders of `slipest estimate` and `compare`
(slipest.codegen.files, slipest.report), the generated files of `slipest codegen`, and `slip_replay --out`.

Kills are real: a child process runs the real writer with ``os.rename``/``os.replace`` wrapped to
SIGKILL the process at the n-th call, so the folder is left exactly as a kill there leaves it. A full
disk is an ENOSPC raised by the n-th write (the real one, on a small tmpfs: scripts/output_safety.py).
"""

from __future__ import annotations

import errno
import os
import shutil
import signal
import stat
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest

from slipest import cli, report
from slipest.codegen import files
from slipest.codegen import generator

ROOT = Path(__file__).resolve().parents[1]


def write_report(out: Path, text: str):
    report.write_outputs(out, {"report.md": lambda p: p.write_text(text), "data.csv": lambda p: p.write_text(text * 3)})


def killed_at(call: str, n: int, code: str, exchange: bool = True, before: str = "") -> int:
    """Run ``code`` in a child whose n-th ``os.<call>`` (after ``before`` ran) kills it first; returns
    its exit status."""
    prog = textwrap.dedent("""
        import os, signal
        from pathlib import Path
        from slipest import report
        from slipest.codegen import files
    """) + textwrap.dedent(before) + textwrap.dedent(f"""
        if not {exchange}:
            files._exchange = lambda a, b: False
        real, count = os.{call}, [0]
        def wrapped(*a, **k):
            count[0] += 1
            if count[0] == {n}:
                os.kill(os.getpid(), signal.SIGKILL)
            return real(*a, **k)
        os.{call} = wrapped
    """) + textwrap.dedent(code)
    return subprocess.run([sys.executable, "-c", prog], cwd=ROOT).returncode


def temp_dirs(parent: Path) -> list[str]:
    return sorted(p.name for p in parent.iterdir() if p.name.startswith(files.TMP_PREFIX))


def test_report_folder_mode_follows_the_umask(tmp_path):
    old = os.umask(0o027)
    try:
        write_report(tmp_path / "a" / "rep", "x")
    finally:
        os.umask(old)
    assert stat.S_IMODE((tmp_path / "a" / "rep").stat().st_mode) == 0o750
    assert stat.S_IMODE((tmp_path / "a").stat().st_mode) == 0o750
    write_report(tmp_path / "rep", "x")
    assert stat.S_IMODE((tmp_path / "rep").stat().st_mode) == 0o777 & ~old


def test_replace_is_one_exchange(tmp_path, monkeypatch):
    out = tmp_path / "rep"
    write_report(out, "old")
    seen = []
    real = files._exchange
    monkeypatch.setattr(files, "_exchange", lambda a, b: seen.append((a, b)) or real(a, b))
    monkeypatch.setattr(os, "rename", lambda *a: pytest.fail("a second rename: not atomic"))
    write_report(out, "new")
    assert len(seen) == 1 and (out / "report.md").read_text() == "new"
    assert (out / "data.csv").read_text() == "new" * 3
    assert temp_dirs(tmp_path) == []


CODE_REPLACE = """
out = Path({out!r})
report.write_outputs(out, {{"report.md": lambda p: p.write_text("new"), "data.csv": lambda p: p.write_text("new")}})
"""


def test_kill_at_any_rename_leaves_the_old_or_the_new_report(tmp_path):
    """With the exchange: a kill before it leaves the old report, after it the new one; the next run
    removes what the killed one left. Without it (the fallback of two renames): a kill between them
    leaves --out absent, and the next run puts the old report back before anything else."""
    out = tmp_path / "rep"
    code = CODE_REPLACE.format(out=str(out))
    # the exchange path: os.rename is not called at all; kill in the removal of the old folder instead
    write_report(out, "old")
    assert killed_at("rmdir", 1, code) == -signal.SIGKILL
    assert (out / "report.md").read_text() == "new"
    left = temp_dirs(tmp_path)
    assert len(left) == 1 and left[0].startswith(".slipest-tmp-")    # the old report, half removed
    write_report(out, "third")
    assert temp_dirs(tmp_path) == [] and (out / "report.md").read_text() == "third"

    # the fallback: kill between the two renames
    write_report(out, "old")
    assert killed_at("rename", 2, code, exchange=False) == -signal.SIGKILL
    assert not out.exists()
    left = temp_dirs(tmp_path)
    assert sorted(n.split("-")[1] for n in left) == ["old", "tmp"], left
    report.check_out_dir(out)      # what every command does first
    assert (out / "report.md").read_text() == "old" and temp_dirs(tmp_path) == []
    # a kill after both renames: the new report, the old one removed by the next run
    assert killed_at("rename", 3, code, exchange=False) == 0    # only two renames: it finishes
    assert (out / "report.md").read_text() == "new" and temp_dirs(tmp_path) == []


def test_a_live_runs_temp_folder_is_kept(tmp_path):
    out = tmp_path / "rep"
    dead = subprocess.Popen([sys.executable, "-c", "pass"])
    dead.wait()
    live = subprocess.Popen([sys.executable, "-c", "import time; time.sleep(60)"])
    try:
        stale = tmp_path / f".slipest-tmp-{dead.pid}-0badc0de"
        running = tmp_path / f".slipest-tmp-{live.pid}-00c0ffee"
        foreign = tmp_path / ".slipest-notes"
        for d in (stale, running, foreign):
            d.mkdir()
            (d / "report.md").write_text("x")
        write_report(out, "new")
        assert not stale.exists() and running.exists() and foreign.exists()
    finally:
        live.kill()
        live.wait()


def test_full_disk_leaves_the_old_report(tmp_path, monkeypatch):
    out = tmp_path / "rep"
    write_report(out, "old")

    def full(p):
        p.write_text("half")
        raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC), str(p))

    with pytest.raises(report.OutputError, match="cannot write data.csv: No space left on device"):
        report.write_outputs(out, {"report.md": lambda p: p.write_text("new"), "data.csv": full})
    assert (out / "report.md").read_text() == "old" and temp_dirs(tmp_path) == []


def test_compare_full_disk_is_one_line_exit_2(tmp_path, monkeypatch, capsys):
    from slipest import compare
    out = tmp_path / "rep"
    real = compare.report_files

    def files_full(results, text):
        fs = real(results, text)
        name = sorted(fs)[-1]

        def full(p):
            raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC), str(p))
        return {**fs, name: full}

    monkeypatch.setattr(compare, "report_files", files_full)
    rc = cli.main(["compare", "--scenario", "p001_radical_cornering", "--estimators", "ekf", "--duration", "1",
                   "--out", str(out)])
    err = [ln for ln in capsys.readouterr().err.splitlines() if ln.startswith("slipest: error")]
    assert rc == 2 and len(err) == 1, err
    assert err[0].endswith(": No space left on device; the folder was left as it was") and f"{out}: cannot write" in err[0]
    assert not out.exists() and temp_dirs(tmp_path) == []


def test_an_unexpected_error_is_one_line_exit_1(tmp_path, monkeypatch, capsys):
    from slipest import compare

    def bug(*a, **k):
        raise TypeError("unsupported operand")

    monkeypatch.setattr(compare, "run_compare", bug)
    rc = cli.main(["compare", "--scenario", "p001_radical_cornering", "--estimators", "ekf", "--out",
                   str(tmp_path / "rep")])
    err = [ln for ln in capsys.readouterr().err.splitlines() if ln.startswith("slipest: ")]
    assert rc == 1 and len(err) == 1, err
    assert err[0].startswith("slipest: internal error: TypeError: unsupported operand; this is a bug")


# -- slipest codegen ------------------------------------------------------------------------------

@pytest.fixture(scope="module")
def generation():
    targets = generator.resolve_models("single_wheel")
    fs = generator.generate_files(targets, generator.parse_precisions("double"),
                                  __import__("slipest.codegen.registry", fromlist=["x"]).parse_estimators("ekf,smo"),
                                  (), [])
    return targets, fs


def old_text(text: str) -> str:
    return text + "/* an earlier generation */\n"


def snapshot(folder: Path) -> dict[str, bytes]:
    return {p.name: p.read_bytes() for p in folder.iterdir() if p.is_file()}


def test_codegen_full_disk_changes_nothing(tmp_path, monkeypatch, generation):
    targets, fs = generation
    out = tmp_path / "gen"
    generator.write_files(fs, out, targets)
    old = {n: old_text(t) for n, t in fs.items()}
    for n, t in old.items():
        (out / n).write_text(t)
    before = snapshot(out)
    calls = [0]
    real = os.fsync

    def fsync(fd):
        calls[0] += 1
        if calls[0] == 3:
            raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))
        return real(fd)

    monkeypatch.setattr(os, "fsync", fsync)
    with pytest.raises(ValueError, match=r"cannot write slip_\w+\.[ch]: No space left on device; no file in .* was "
                                         r"changed"):
        generator.write_files(fs, out, targets)
    assert snapshot(out) == before and temp_dirs(out) == []


def test_codegen_killed_between_renames_leaves_whole_files(tmp_path, generation):
    targets, fs = generation
    out = tmp_path / "gen"
    generator.write_files(fs, out, targets)
    for n, t in fs.items():
        (out / n).write_text(old_text(t))
    before = """
from slipest.codegen import generator
targets = generator.resolve_models("single_wheel")
fs = generator.generate_files(targets, generator.parse_precisions("double"),
                              __import__("slipest.codegen.registry", fromlist=["x"]).parse_estimators("ekf,smo"), (), [])
"""
    code = f"generator.write_files(fs, Path({str(out)!r}), targets)\n"
    assert killed_at("replace", 3, code, before=before) == -signal.SIGKILL
    now = snapshot(out)
    new = [n for n in fs if now[n] == fs[n].encode()]
    old = [n for n in fs if now[n] == old_text(fs[n]).encode()]
    assert len(new) == 2 and len(new) + len(old) == len(fs)     # every file whole: old or new
    assert len(temp_dirs(out)) == 1
    written, _ = generator.write_files(fs, out, targets)          # the next run finishes the job
    assert sorted(written) == sorted(old) and temp_dirs(out) == []
    assert snapshot(out) == {n: t.encode() for n, t in fs.items()}


# -- slip_replay --out ----------------------------------------------------------------------------

@pytest.fixture(scope="module")
def slip_replay():
    if shutil.which("cmake") is None:
        pytest.skip("slip_replay needs cmake and a C compiler")
    from slipest.codegen import runtime
    if hasattr(runtime, "tool"):
        return runtime.tool("slip_replay", "double")
    return runtime.replay_executable("double", log=sys.stderr)


@pytest.mark.parametrize("kind", ["folder", "fifo", "symlink", "device", "tmp fifo"])
def test_slip_replay_out_refuses_what_is_not_a_regular_file(tmp_path, slip_replay, kind):
    src = tmp_path / "in.csv"
    src.write_text("t,u_w_l,u_w_r,z_X,z_Y,z_phi\n0,1,1,0,0,0\n0.02,1,1,,,\n")
    out = tmp_path / "out.csv"
    if kind == "folder":
        out.mkdir()
    elif kind == "fifo":
        os.mkfifo(out)
    elif kind == "symlink":
        (tmp_path / "target.csv").write_text("keep")
        out.symlink_to(tmp_path / "target.csv")
    elif kind == "device":
        if os.geteuid() != 0:
            pytest.skip("a device node needs root")
        os.mknod(out, 0o644 | stat.S_IFCHR, os.makedev(1, 3))
    else:
        os.mkfifo(tmp_path / "out.csv.tmp")
    mode = os.lstat(out).st_mode if kind != "tmp fifo" else None
    r = subprocess.run([str(slip_replay), "--model", "skid_steer", "--estimator", "ekf", "--out", str(out), str(src)],
                       capture_output=True, text=True, timeout=60)
    assert r.returncode == 2 and "exists and is not a regular file" in r.stderr, r.stderr
    if mode is not None:
        assert os.lstat(out).st_mode == mode
    if kind == "symlink":
        assert (tmp_path / "target.csv").read_text() == "keep"
    # a regular file, and a stale regular .tmp of a killed run, are replaced
    for p in (out, tmp_path / "out.csv.tmp"):
        if p.is_dir() and not p.is_symlink():
            p.rmdir()
        elif p.exists() or p.is_symlink():
            p.unlink()
    out.write_text("old")
    (tmp_path / "out.csv.tmp").write_text("stale")
    r = subprocess.run([str(slip_replay), "--model", "skid_steer", "--estimator", "ekf", "--out", str(out), str(src)],
                       capture_output=True, text=True, timeout=60)
    assert r.returncode == 0, r.stderr
    assert out.read_text().startswith("t,X,Y,phi") and not (tmp_path / "out.csv.tmp").exists()
