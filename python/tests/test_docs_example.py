"""The example of docs/python.md, executed block by block as one script (so it cannot rot)."""
import pathlib
import re

DOC = pathlib.Path(__file__).resolve().parents[2] / "docs" / "python.md"


def test_docs_python_example_runs(tmp_path, monkeypatch, capsys):
    blocks = re.findall(r"```python\n(.*?)```", DOC.read_text(), flags=re.S)
    assert len(blocks) >= 5, "docs/python.md lost its example blocks"
    monkeypatch.chdir(tmp_path)
    namespace = {}
    for number, block in enumerate(blocks, 1):
        exec(compile(block, f"{DOC.name} block {number}", "exec"), namespace)
    output = capsys.readouterr().out
    assert "gamma = " in output and "B: expected 2 x 2, got 1 x 2" in output
    assert "infeasible" in output
