"""The README's Python example runs as printed (a user copies it first)."""

import re
from pathlib import Path

README = Path(__file__).resolve().parents[1] / "README.md"


def test_every_python_block_in_the_readme_runs():
    blocks = re.findall(r"```python\n(.*?)```", README.read_text(encoding="utf-8"), re.S)
    assert blocks, "the README has no Python example"
    for block in blocks:
        exec(compile(block, str(README), "exec"), {"__name__": "readme_example"})


def test_the_readme_names_exactly_the_two_commands():
    text = README.read_text(encoding="utf-8")
    bash_blocks = re.findall(r"```bash\n(.*?)```", text, re.S)
    assert [b.strip() for b in bash_blocks] == [
        "python3 -m venv .venv && .venv/bin/pip install . && .venv/bin/pregme reproduce --quick",
        "bash scripts/test.sh",
    ]
