"""``make paper``: reproduce the figures and tables of Shi et al. (see :mod:`paper`).

Usage: python tools/make_paper.py [--out DIR] [--quick] [--no-progress]
"""

from __future__ import annotations

import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))

from paper.runner import main  # noqa: E402

if __name__ == '__main__':
    sys.exit(main())
