"""README.md's examples run verbatim.

Conventions (what keeps this test green when the README changes):

- Every fenced block whose info string is ``bash`` is run as one script by
  ``bash -e -o pipefail`` and every ``python`` block by this interpreter, in README
  order, all in ONE fresh temporary folder: a later block may use what an earlier one
  wrote (``shoefem study`` -> ``shoefem export-lookup`` -> ``shoefem ride --lining-table``).
  So write examples that are cheap (coarse meshes, rigid rails, few load steps, short
  rides) and self-contained (create input files in the block, e.g. with a here-document).
- A block directly preceded by a line ``<!-- readme-test: skip: REASON -->`` is not run:
  installation, the full reproduction, benchmarks, the test suite itself. The reason
  is required. Blocks with another info string (or none) are text and never run.
- ``shoefem`` and ``python`` resolve to this checkout and this interpreter: the
  interpreter's bin folder leads PATH and the repository root leads PYTHONPATH.

The fast tests check the conventions themselves (the set-up commands CI relies on, one
example per subcommand, no stray markers); the slow one runs the blocks.
"""

from __future__ import annotations

import os
import pkgutil
import re
import subprocess
import sys
import time
from pathlib import Path
from typing import NamedTuple

import pytest

import shoefem.cli

ROOT = Path(__file__).resolve().parents[1]
README = ROOT / "README.md"
SKIP = re.compile(r"^<!--\s*readme-test:\s*skip:\s*(?P<reason>\S.*?)\s*-->$")
FENCE = re.compile(r"^```(?P<info>[\w+-]*)\s*$")
SETUP_COMMANDS = ('pip install . && shoefem reproduce --out results',
                  'pip install ".[test]" && python -m pytest')   # .ci/run runs the second
BLOCK_TIMEOUT_S = 3600   # a guard only: reproduce --quick takes minutes idle, many times that under heavy load


class Block(NamedTuple):
    language: str
    code: str
    line: int            # 1-based line of the opening fence
    skip_reason: str | None


def read_blocks(text: str) -> list[Block]:
    """The fenced blocks of a Markdown text, with the skip marker of the line above each."""
    blocks, lines, i = [], text.splitlines(), 0
    while i < len(lines):
        opening = FENCE.match(lines[i])
        if not opening:
            i += 1
            continue
        above = lines[i - 1].strip() if i > 0 else ""
        marker = SKIP.match(above)
        end = next((j for j in range(i + 1, len(lines)) if lines[j].startswith("```")), None)
        if end is None:
            raise ValueError(f"README.md line {i + 1}: code block never closed")
        blocks.append(Block(opening["info"], "\n".join(lines[i + 1:end]) + "\n", i + 1,
                            marker["reason"] if marker else None))
        i = end + 1
    return blocks


def runnable(blocks: list[Block]) -> list[Block]:
    return [b for b in blocks if b.language in ("bash", "python") and b.skip_reason is None]


def _commands(code: str) -> list[str]:
    """Shell command lines of a block, continuation lines joined, comments dropped."""
    joined = re.sub(r"\s*\\\n\s*", " ", code)
    return [line.split(" #")[0].strip() for line in joined.splitlines()
            if line.strip() and not line.lstrip().startswith("#")]


def test_setup_block_comes_first_and_is_not_run():
    blocks = read_blocks(README.read_text())
    first = blocks[0]
    assert first.language == "bash" and tuple(_commands(first.code)) == SETUP_COMMANDS
    assert first.skip_reason, "the set-up block installs and runs the whole suite: mark it skipped"


def test_markers_sit_above_blocks_and_state_a_reason():
    lines = README.read_text().splitlines()
    for number, line in enumerate(lines, start=1):
        if "readme-test" in line:
            assert SKIP.match(line.strip()), f"README.md line {number}: malformed marker {line!r}"
            assert number < len(lines) and FENCE.match(lines[number]), \
                f"README.md line {number}: a skip marker must be the line right above a ``` fence"


def test_every_subcommand_has_a_run_example():
    names = [info.name for info in pkgutil.iter_modules(shoefem.cli.__path__) if not info.name.startswith("_")]
    commands = {__import__(f"shoefem.cli.{name}", fromlist=["NAME"]).NAME for name in names}
    run_text = "\n".join(b.code for b in runnable(read_blocks(README.read_text())) if b.language == "bash")
    missing = sorted(name for name in commands if not re.search(rf"(^|[\s;&|(])shoefem {re.escape(name)}\b",
                                                                run_text, re.M))
    assert not missing, f"README.md has no run example of: {', '.join(missing)}"


def test_readme_stays_short():
    """A README for users (issue 13): measurement history lives in benchmarks/RESULTS.md."""
    assert len(README.read_text().splitlines()) <= 200


def test_block_reader_on_a_small_text():
    text = ("x\n<!-- readme-test: skip: slow -->\n```bash\nshoefem a \\\n  --b 1   # note\n```\n"
            "```python\nprint(1)\n```\n```\nplain\n```\n")
    blocks = read_blocks(text)
    assert [(b.language, b.line, b.skip_reason) for b in blocks] == [("bash", 3, "slow"), ("python", 7, None),
                                                                     ("", 10, None)]
    assert _commands(blocks[0].code) == ["shoefem a --b 1"]
    assert runnable(blocks) == [blocks[1]]


def _environment() -> dict[str, str]:
    env = dict(os.environ)
    env["PATH"] = os.pathsep.join([str(Path(sys.executable).parent), env.get("PATH", "")])
    env["PYTHONPATH"] = os.pathsep.join(filter(None, [str(ROOT), env.get("PYTHONPATH", "")]))
    env.setdefault("MPLBACKEND", "Agg")
    return env


@pytest.mark.slow
def test_readme_blocks_run_verbatim(tmp_path):
    blocks = runnable(read_blocks(README.read_text()))
    assert blocks, "README.md has no runnable block"
    env, timings = _environment(), []
    for block in blocks:
        program = ["bash", "-e", "-o", "pipefail", "-c", block.code] if block.language == "bash" \
            else [sys.executable, "-c", block.code]
        start = time.perf_counter()
        done = subprocess.run(program, cwd=tmp_path, env=env, capture_output=True, text=True,
                              timeout=BLOCK_TIMEOUT_S)
        timings.append(f"line {block.line}: {time.perf_counter() - start:.1f} s")
        assert done.returncode == 0, (f"README.md block at line {block.line} exited with {done.returncode}\n"
                                      f"--- block ---\n{block.code}--- stdout ---\n{done.stdout[-4000:]}"
                                      f"--- stderr ---\n{done.stderr[-4000:]}")
    print("README blocks:", "; ".join(timings))
