"""The repository explains itself: no tracked file points outside it, and every link
between its documents lands on a file and a heading that exist."""

import pathlib
import re
import subprocess

import pytest

ROOT = pathlib.Path(__file__).parents[2]

#: Names of documents that live outside the repository; split so this file does not match.
OUTSIDE = ["NOTES" + ".md", "DESIGN" + ".md", "STYLE" + ".md", "../" + "shared"]

MARKDOWN_LINK = re.compile(r"\[[^\]]*\]\(([^)\s]+)\)")
DOC_PATH = re.compile(r"\bdocs/[\w/]+\.md(?:#[\w-]+)?")


def tracked_files() -> list[pathlib.Path]:
    try:
        listing = subprocess.run(["git", "ls-files", "-z"], cwd=ROOT, capture_output=True, text=True, check=True)
    except (OSError, subprocess.CalledProcessError):
        pytest.skip("not a git checkout")
    return [ROOT / name for name in listing.stdout.split("\0") if name]


def text_of(path: pathlib.Path) -> str:
    try:
        return path.read_text(encoding="utf-8")
    except (UnicodeDecodeError, FileNotFoundError):
        return ""


def anchors(markdown: str) -> set[str]:
    """GitHub's heading anchors: lower case, punctuation dropped, spaces to hyphens."""
    headings = re.findall(r"^#{1,6}\s+(.+?)\s*$", markdown, flags=re.MULTILINE)
    return {re.sub(r"[^\w\- ]", "", h.lower()).replace(" ", "-") for h in headings}


def resolves(target: pathlib.Path, anchor: str) -> bool:
    if not target.is_file():
        return False
    return not anchor or anchor in anchors(text_of(target))


def test_no_tracked_file_refers_outside_the_repository():
    offenders = [f"{path.relative_to(ROOT)}: {name}" for path in tracked_files()
                 for name in OUTSIDE if name in text_of(path)]
    assert offenders == []


def test_every_markdown_link_resolves():
    broken = []
    for path in tracked_files():
        if path.suffix != ".md":
            continue
        for link in MARKDOWN_LINK.findall(text_of(path)):
            if re.match(r"[a-z]+:", link):
                continue  # a web address
            file_part, _, anchor = link.partition("#")
            target = (path.parent / file_part) if file_part else path
            if not resolves(target, anchor):
                broken.append(f"{path.relative_to(ROOT)}: {link}")
    assert broken == []


def test_every_docs_path_named_in_a_file_exists():
    missing = []
    for path in tracked_files():
        for reference in DOC_PATH.findall(text_of(path)):
            file_part, _, anchor = reference.partition("#")
            if not resolves(ROOT / file_part, anchor):
                missing.append(f"{path.relative_to(ROOT)}: {reference}")
    assert missing == []
