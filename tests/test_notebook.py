"""examples/notebook/slipest_tour.ipynb executes without an error (a fresh kernel of this Python, its
folder as the working directory), every code cell gives output, and the outputs say what the notebook
claims (the tables, predict + update == step, the generated files)."""

from __future__ import annotations

import sys
from pathlib import Path

import pytest

nbformat = pytest.importorskip("nbformat", reason="the test extra: pip install -e '.[test]'")
nbclient = pytest.importorskip("nbclient", reason="the test extra: pip install -e '.[test]'")
pytest.importorskip("ipykernel", reason="the test extra: pip install -e '.[test]'")

NOTEBOOK = Path(__file__).resolve().parents[1] / "examples" / "notebook" / "slipest_tour.ipynb"


def text_of(output) -> str:
    if output.get("output_type") == "stream":
        return output.get("text", "")
    data = output.get("data", {})
    return data.get("text/markdown", "") + data.get("text/plain", "")


def test_notebook_runs():
    nb = nbformat.read(NOTEBOOK, as_version=4)
    assert not any(c.get("outputs") for c in nb.cells if c.cell_type == "code"), "commit the notebook unexecuted"
    client = nbclient.NotebookClient(nb, timeout=300, kernel_name="python3",
                                     resources={"metadata": {"path": str(NOTEBOOK.parent)}})
    client.execute()
    code = [c for c in nb.cells if c.cell_type == "code"]
    with_output = [c for c in code if c.outputs]
    for c in code:
        assert not any(o.output_type == "error" for o in c.outputs), c.source
    assert len(with_output) == len(code), [c.source[:60] for c in code if not c.outputs]
    text = "\n".join(text_of(o) for c in code for o in c.outputs)
    images = sum("image/png" in o.get("data", {}) for c in code for o in c.outputs)
    for words in ("p001_gradual_cornering", "held: stopped %", "predict + update == step: True",
                  "slip_single_wheel_ekf_d.c", "#define SLIP_SINGLE_WHEEL_NX 5"):
        assert words in text, words
    assert images == 2
    print(f"\n{NOTEBOOK.name}: {len(code)} code cells executed, {len(with_output)} with output, {images} figures",
          file=sys.stderr)
