"""What every study does at its end: print the table, optionally write the numbers as JSON."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any


def write_json(path: Path | None, data: Any) -> None:
    """Write ``data`` to ``path`` (made if needed) as indented JSON and say so; None: skip."""
    if path is None:
        return
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(data, indent=1))
    print(f"wrote {path}")
