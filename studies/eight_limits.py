"""Peak speed and acceleration of the eight-shape, eq. (9.13), at full speed.

    python -m studies.eight_limits

Prints JSON: v_max [m/s] and a_max [m/s²] of eq. (9.13) on a 1e-5 s grid over one lap,
the numbers ``learnfly.trajectory`` and ``docs/`` quote.
"""

from __future__ import annotations

import json

import numpy as np

from learnfly.trajectory import eight_913


def limits(step: float = 1e-5) -> dict[str, float]:
    s = np.arange(0.0, 4.0 + step, step)
    _, v, a = eight_913(s)
    return {"v_max": float(np.linalg.norm(v, axis=1).max()),
            "a_max": float(np.linalg.norm(a, axis=1).max()),
            "v_max_closed_form": float(np.pi / np.sqrt(2.0))}


if __name__ == "__main__":
    print(json.dumps(limits(), indent=1))
