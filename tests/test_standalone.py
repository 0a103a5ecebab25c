"""The repository stands alone: no file points outside it (a user clones only this repo)."""

from __future__ import annotations

import re
import subprocess
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
OUTSIDE = re.compile(r"\.\./shared|REPRODUCTION\.md|px4-emulation\.md|DESIGN\.md|STYLE\.md|"
                     r"/work/|/root/|/home/\w|/tmp/bl")
DOC_LINK = re.compile(r"docs/[a-z0-9_]+\.md")


def tracked_files() -> list[Path]:
    out = subprocess.run(["git", "ls-files", "-co", "--exclude-standard"], cwd=ROOT,
                         capture_output=True, text=True, check=True).stdout.split()
    return [ROOT / p for p in out if (ROOT / p).is_file()]


def test_no_file_points_outside_the_repository():
    me = Path(__file__).resolve()
    bad = []
    for path in tracked_files():
        if path.resolve() == me:
            continue
        try:
            text = path.read_text()
        except (UnicodeDecodeError, OSError):
            continue
        bad += [f"{path.relative_to(ROOT)}:{n}: {line.strip()[:80]}"
                for n, line in enumerate(text.splitlines(), 1) if OUTSIDE.search(line)]
    assert bad == []


def test_every_cited_doc_exists():
    missing = set()
    for path in tracked_files():
        if path.suffix not in (".py", ".md", ".yaml", ".toml"):
            continue
        missing |= {m for m in DOC_LINK.findall(path.read_text()) if not (ROOT / m).is_file()}
    assert sorted(missing) == []
