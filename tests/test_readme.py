"""Every Python block of the README runs as written (in a fresh interpreter, outside the repo)."""

from __future__ import annotations

import re
import subprocess
import sys
from pathlib import Path

import pytest

README = Path(__file__).resolve().parents[1] / "README.md"
BLOCKS = re.findall(r"```python\n(.*?)```", README.read_text(encoding="utf-8"), flags=re.S)


def test_the_readme_has_python_examples():
    assert BLOCKS, "README.md has no ```python block"


@pytest.mark.parametrize("index", range(len(BLOCKS)))
def test_readme_python_block_runs(index, tmp_path):
    out = subprocess.run([sys.executable, "-c", BLOCKS[index]], cwd=tmp_path, capture_output=True, text=True, timeout=600)
    assert out.returncode == 0, f"README block {index + 1} failed:\n{BLOCKS[index]}\n{out.stderr[-3000:]}"


def _usage_lines() -> list[str]:
    text = README.read_text(encoding="utf-8")
    block = text.split("## Using it", 1)[1].split("```bash\n", 1)[1].split("```", 1)[0]
    return [line.split("#", 1)[0].strip() for line in block.splitlines() if line.strip().startswith("cmrobot ")]


def test_every_documented_command_line_parses():
    """The options the README shows exist (argparse exits 2 on an unknown one)."""
    import shlex

    from cmrobot.cli import get_argument_parser

    lines = _usage_lines()
    assert len(lines) >= 8
    for line in lines:
        args = get_argument_parser().parse_args(shlex.split(line)[1:])
        assert callable(args.handler), line
