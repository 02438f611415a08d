"""The docs site and the README: `mkdocs build --strict` (every link, every nav entry, the API reference
from the docstrings, the included C header), the benchmark pages are generated pages of a script that
writes them, and the README's `slipest estimate` commands run as written."""

import os
import re
import shlex
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
DOCS = ROOT / "docs"
sys.path.insert(0, str(ROOT / "scripts"))
import docpage  # noqa: E402


def test_mkdocs_build_strict(tmp_path):
    mkdocs = Path(sys.executable).with_name("mkdocs")
    assert mkdocs.exists() or shutil.which("mkdocs"), "mkdocs missing: pip install -e '.[docs]' (./tasks setup does)"
    env = dict(os.environ, NO_MKDOCS_2_WARNING="1")
    p = subprocess.run([str(mkdocs) if mkdocs.exists() else "mkdocs", "build", "--strict", "-d", str(tmp_path / "site")],
                       cwd=ROOT, capture_output=True, text=True, env=env, timeout=600)
    assert p.returncode == 0, p.stderr[-4000:]
    api = (tmp_path / "site" / "python-api" / "index.html").read_text()
    assert "ekf_step_function" in api and "KalmanRunner" in api  # the reference came from the docstrings
    c_api = (tmp_path / "site" / "c-runtime" / "index.html").read_text()
    assert "slip_ekf_step" in c_api  # slipest.h was included


def test_benchmark_pages_are_written_by_their_scripts():
    pages = sorted((DOCS / "bench").glob("*.md"))
    assert pages
    for page in pages:
        first = page.read_text().splitlines()[0]
        m = re.fullmatch(re.escape(docpage.MARKER) + r"(\w+\.py) on \d{4}-\d\d-\d\d; do not edit: rerun the command below -->",
                         first)
        assert m, f"{page}: not a generated page (first line {first!r})"
        script = (ROOT / "scripts" / m.group(1)).read_text()
        assert "docpage.main(main" in script, f"{page}: {m.group(1)} does not write docs pages"
    hand = [p for p in DOCS.glob("*.md")] + list((DOCS / "estimators").glob("*.md"))
    assert not [p for p in hand if p.read_text().startswith(docpage.MARKER)]


def test_docpage_writes_what_the_script_prints(tmp_path, capsys):
    def script_main(argv):
        print("| a | b |\n|---|---|\n| 1 | 2 |")
        return 0 if argv == ["--x", "1"] else 3

    page = tmp_path / "p.md"
    assert docpage.main(script_main, "p", "A title", ["--x", "1", "--page", str(page)]) == 0
    text = page.read_text()
    assert text.startswith(docpage.MARKER) and "# A title" in text and "| 1 | 2 |" in text
    assert "scripts/" in text and "--x 1" in text and "--page" not in text.split("```")[1]
    page.unlink()
    assert docpage.main(script_main, "p", "A title", ["--page", str(page)]) == 3 and not page.exists()
    assert docpage.main(script_main, "p", "A title", ["--x", "1", "--no-page", "--page", str(page)]) == 0
    assert not page.exists() and "| 1 | 2 |" in capsys.readouterr().out


def readme_estimate_commands() -> list[list[str]]:
    cmds = []
    for line in (ROOT / "README.md").read_text().splitlines():
        line = line.split("#", 1)[0].strip()
        if line.startswith(".venv/bin/slipest estimate "):
            cmds.append(shlex.split(line)[1:])
    return cmds


def test_the_readme_is_short_and_links_to_pages_that_exist():
    text = (ROOT / "README.md").read_text()
    assert len(text.splitlines()) <= 200
    links = re.findall(r"\]\((docs/[^)#]+)", text)
    assert links and all((ROOT / link).is_file() for link in links), links


@pytest.mark.parametrize("args", readme_estimate_commands(), ids=lambda a: Path(a[1]).parent.name)
def test_readme_estimate_commands_run_as_written(args, tmp_path):
    """Each README `slipest estimate` command, from the repository root, with --out moved to a temporary
    folder (a later --out wins)."""
    p = subprocess.run([sys.executable, "-m", "slipest", *args, "--out", str(tmp_path / "e")], cwd=ROOT,
                       capture_output=True, text=True, timeout=600)
    assert p.returncode == 0, p.stderr
    assert (tmp_path / "e" / "report.md").is_file() and (tmp_path / "e" / "estimates.csv").is_file()


def test_the_readme_has_estimate_commands():
    assert len(readme_estimate_commands()) >= 2
