"""`./tasks test`'s output (scripts/pytest_per_file.py): one line per test file with its counts and the
overall count, no dot per test; pytest's summary and failures still at the end."""

import os
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def test_one_line_per_file_and_no_dots(tmp_path):
    (tmp_path / "test_a.py").write_text("def test_1(): pass\ndef test_2(): pass\n"
                                        "import pytest\n@pytest.mark.skip(reason='r')\ndef test_3(): pass\n")
    (tmp_path / "test_b.py").write_text("def test_ok(): pass\ndef test_bad(): assert 1 == 2\n")
    env = dict(os.environ, PYTHONPATH=str(ROOT / "scripts"))
    r = subprocess.run([sys.executable, "-m", "pytest", "-q", "-p", "pytest_per_file", "-p", "no:cacheprovider",
                        str(tmp_path)], capture_output=True, text=True, cwd=tmp_path, env=env)
    assert r.returncode == 1, r.stdout + r.stderr
    lines = r.stdout.splitlines()
    assert lines[0] == "running 5 tests in 2 files: one line per file when it is done"
    assert lines[1].startswith("test_a.py: 2 passed, 1 skipped in ") and "[3/5 tests, " in lines[1]
    assert "left]" in lines[1]
    assert lines[2].startswith("test_b.py: 1 failed, 1 passed in ") and lines[2].endswith("elapsed]")
    assert "assert 1 == 2" in r.stdout and "1 failed, 3 passed, 1 skipped" in lines[-1]
    assert not any(set(ln) <= set(".sF") and ln for ln in lines)  # no line of progress letters
