"""tools/model_gap_study.py's accounting: rates per kind and per outside cause, and a page
that shows only the kinds its draw holds (the study's numbers are what docs quote)."""

import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[2] / 'tools'))
import model_gap_study as study  # noqa: E402


def _row(index, kind, hidden, found, gap=(5.0, 1.0)):
    return {'index': index, 'kind': kind, 'rpm': 3000.0, 'spalled': False, 'noise_rel': 0.0,
            'hidden': hidden, 'params': {}, 'found': found, 'variants': [''] * len(found),
            'gaps': [], 'gap_initial': gap[0], 'gap_final': gap[1], 'unexplained': 1,
            'verdict': '', 'seconds': 1.0}


def test_outside_causes_are_counted_per_cause_and_absent_kinds_are_not_shown(tmp_path):
    rows = [_row(0, 'outside', ['bearing_defect'], []),
            _row(1, 'outside', ['bearing_defect'], []),
            _row(2, 'outside', ['interference_line'], ['noise_floor'], (9.0, 6.0)),
            _row(3, 'outside', ['interference_line'], [])]
    s = study.summarise(rows)
    assert s['outside_nothing_named'] == (3, 4)
    assert s['outside_nothing_named_by_cause'] == {'bearing_defect': (2, 2),
                                                   'interference_line': (1, 2)}
    assert s['gap_closed_3x_when_found'] == (0, 1)
    page = tmp_path / 'page.md'
    study.write_page(page, s, rows, 'cmd', 'raw.json')
    text = page.read_text(encoding='utf-8')
    assert 'bearing defect 2/2' in text and 'interference line 1/2' in text
    assert 'single effects (>= 90 %)' not in text and 'Confusion matrix' not in text
    assert '| 2 | outside |' in text and '| 3 | outside |' not in text  # the miss only
    assert 'Raw results: `raw.json`' in text


def test_outside_causes_are_counted_as_reported_for_what_they_are(tmp_path):
    # An interference line reported as impulsive content (the kurtosis test's reading of a
    # line near the shaft grid, before the off-grid test) is not reported as what it is.
    rows = [_row(0, 'outside', ['bearing_defect'], []),
            _row(1, 'outside', ['interference_line'], []),
            _row(2, 'outside', ['interference_line'], [])]
    rows[0]['verdict'] = 'unexplained residual: impulsive content not locked to the shafts'
    rows[1]['verdict'] = 'unexplained residual: a line not locked to the shafts at 133.4 Hz'
    rows[2]['verdict'] = 'unexplained residual: impulsive content not locked to the shafts'
    s = study.summarise(rows)
    assert s['outside_reported_as_its_kind'] == {'bearing_defect': (1, 1),
                                                 'interference_line': (1, 2)}
    page = tmp_path / 'page.md'
    study.write_page(page, s, rows, 'cmd', 'raw.json')
    assert '"a line not locked to the shafts" 1/2' in page.read_text(encoding='utf-8')
