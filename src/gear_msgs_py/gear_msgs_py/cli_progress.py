"""Progress bars of the command-line tools (UI only: the libraries report through callbacks).

Long library operations (:func:`gear_sim_node.model.simulate`,
:func:`gear_msgs_py.bag.write_frames_bag`, :func:`gear_msgs_py.bag.read_frames_bag`) take a
``progress`` callable ``(done, total) -> None``; a CLI passes the one :func:`progress_bar`
yields, which draws a tqdm bar on stderr when stderr is a terminal.
"""

from __future__ import annotations

import sys
from collections.abc import Callable, Iterator
from contextlib import contextmanager

__all__ = ['Progress', 'progress_bar']

#: ``progress(done, total)``: units done so far out of ``total``, called as work advances.
Progress = Callable[[int, int], None]


@contextmanager
def progress_bar(desc: str, *, unit: str = 'sample', enabled: bool = True
                 ) -> Iterator[Progress | None]:
    """Yield a progress callback drawing a tqdm bar, or ``None`` when disabled/not a terminal."""
    if not (enabled and sys.stderr.isatty()):
        yield None
        return
    from tqdm import tqdm

    with tqdm(total=0, unit=unit, unit_scale=True, desc=desc, file=sys.stderr) as bar:
        def update(done: int, total: int) -> None:
            if bar.total != total:
                bar.total = total
                bar.refresh()
            bar.update(done - bar.n)

        yield update
