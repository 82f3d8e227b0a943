"""gear_msgs_py.cli_progress: the CLIs' bar, drawn only on a terminal, fed by callbacks."""

from __future__ import annotations

import io

from gear_msgs_py.cli_progress import progress_bar


class FakeTerminal(io.StringIO):
    def isatty(self) -> bool:
        return True


def test_no_bar_when_disabled_or_not_a_terminal(monkeypatch):
    monkeypatch.setattr('sys.stderr', io.StringIO())
    with progress_bar('x') as progress:
        assert progress is None
    monkeypatch.setattr('sys.stderr', FakeTerminal())
    with progress_bar('x', enabled=False) as progress:
        assert progress is None


def test_on_a_terminal_the_callback_moves_the_bar_to_the_total(monkeypatch):
    term = FakeTerminal()
    monkeypatch.setattr('sys.stderr', term)
    with progress_bar('writing b', unit='sample') as progress:
        assert progress is not None
        progress(4096, 10_000)
        progress(10_000, 10_000)
    assert 'writing b' in term.getvalue() and '100%' in term.getvalue()
