"""Every code block a reader may paste runs: each fenced Python block of README.md and
docs/ runs on its own in a fresh interpreter, and the README's C++ quickstart is the
compiled example examples/00_quickstart.cpp."""

import os
import pathlib
import re
import subprocess
import sys

import pytest

ROOT = pathlib.Path(__file__).parents[2]
DOCUMENTS = [ROOT / "README.md", *sorted((ROOT / "docs").rglob("*.md"))]
QUICKSTART = ROOT / "examples" / "00_quickstart.cpp"
#: Seconds a block may take; the slowest builds and solves a time-optimal NLP.
TIMEOUT = 600


def fenced_blocks(markdown: str, language: str) -> list[str]:
    """The bodies of the blocks opened by ```language, in order."""
    return re.findall(rf"^```{language}[ \t]*\n(.*?)^```[ \t]*$", markdown, flags=re.MULTILINE | re.DOTALL)


def python_blocks() -> list[tuple[str, str]]:
    blocks = []
    for path in DOCUMENTS:
        for number, body in enumerate(fenced_blocks(path.read_text(encoding="utf-8"), "python"), start=1):
            blocks.append((f"{path.relative_to(ROOT)}#{number}", body))
    return blocks


BLOCKS = python_blocks()


def test_the_extraction_finds_the_readme_quickstart():
    assert any(name.startswith("README.md#") for name, _ in BLOCKS)
    assert fenced_blocks("text\n```python\nprint(1)\n```\n```text\nno\n```\n", "python") == ["print(1)\n"]


@pytest.mark.parametrize("body", [body for _, body in BLOCKS], ids=[name for name, _ in BLOCKS])
def test_python_block_runs_when_pasted(body, tmp_path):
    environment = dict(os.environ, MPLBACKEND="Agg")
    result = subprocess.run([sys.executable, "-c", body], cwd=tmp_path, capture_output=True, text=True,
                            timeout=TIMEOUT, env=environment)
    assert result.returncode == 0, result.stderr
    assert result.stdout.strip(), "a block prints what it computes"


def quickstart_body() -> str:
    """The lines of examples/00_quickstart.cpp between its two marker comments, dedented."""
    text = QUICKSTART.read_text(encoding="utf-8")
    match = re.search(r"^[ \t]*// quickstart begin\n(.*?)^[ \t]*// quickstart end\n", text,
                      flags=re.MULTILINE | re.DOTALL)
    assert match, "00_quickstart.cpp marks the README's lines"
    lines = match.group(1).splitlines()
    indent = min(len(line) - len(line.lstrip()) for line in lines if line.strip())
    return "\n".join(line[indent:] for line in lines) + "\n"


def test_readme_cpp_quickstart_is_the_compiled_example():
    readme_cpp = fenced_blocks((ROOT / "README.md").read_text(encoding="utf-8"), "cpp")
    assert readme_cpp, "README.md has a C++ quickstart"
    assert readme_cpp[0] == quickstart_body()


def test_the_quickstart_example_is_built_and_run_by_ctest():
    cmake = (ROOT / "examples" / "CMakeLists.txt").read_text(encoding="utf-8")
    assert re.search(r"foreach\(example[^)]*\b00_quickstart\b", cmake)
