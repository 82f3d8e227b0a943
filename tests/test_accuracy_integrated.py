"""tools/accuracy_integrated.py in its --quick form: runs, writes its section, replaces it."""

import sys
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO / 'tools'))

import accuracy_integrated  # noqa: E402


def test_quick_study_writes_a_section_that_a_second_run_replaces(tmp_path, capsys):
    md = tmp_path / 'accuracy.md'
    md.write_text('# Diagnosis accuracy\n\nhand-written text stays\n')
    assert accuracy_integrated.main(quick=True, datasets=('synthetic',), progress=False,
                                    out_md=md) == 0
    first = md.read_text()
    assert 'hand-written text stays' in first
    assert first.count(accuracy_integrated.BEGIN) == 1
    assert '| 10 | 1.00' in first  # H exact at 10 dB after 1 and 5 s
    assert 'False alarms on healthy records' in first
    assert accuracy_integrated.main(quick=True, datasets=('synthetic',), progress=False,
                                    out_md=md) == 0
    second = md.read_text()
    assert second.count(accuracy_integrated.BEGIN) == 1
    assert second.count('hand-written text stays') == 1
    capsys.readouterr()


def test_rates_count_h_only_on_double_spalls_named_on_the_pinion():
    o = accuracy_integrated.Outcome
    rows = [o('d', 'H1', 1500.0, -10.0, 0, 30.0, True, 'pinion', 'double', 1, 700, 3.0, 'c'),
            o('d', 'H1', 1500.0, -10.0, 1, 30.0, True, 'gear', 'double', 1, 700, 3.0, 'c'),
            o('d', 'single', 1500.0, -10.0, 0, 30.0, True, 'pinion', 'single', -1, 700, 3.0,
              'c'),
            o('d', 'healthy', 1500.0, -10.0, 0, 30.0, False, '', 'none', -1, 700, 0.4, 'e')]
    h = accuracy_integrated.rates(rows, 'h')[('d', -10.0, 30.0)]
    assert (h.hits, h.trials) == (1, 2)
    fa = accuracy_integrated.rates(rows, 'false_alarm')[('d', -10.0, 30.0)]
    assert (fa.hits, fa.trials) == (0, 1)


def test_h_precision_counts_every_reported_h_and_names_the_wrong_ones():
    o = accuracy_integrated.Outcome
    rows = [o('d', 'H1', 1500.0, -10.0, 0, 30.0, True, 'pinion', 'double', 1, 700, 3.0, 'c'),
            o('d', 'H1', 4500.0, -10.0, 1, 30.0, True, 'pinion', 'double', 0, 700, 3.0, 'c'),
            o('d', 'H0', 4500.0, -10.0, 1, 30.0, True, 'gear', 'double', 0, 700, 3.0, 'c'),
            o('d', 'healthy', 1500.0, 30.0, 0, 60.0, True, 'gear', 'double', 7, 700, 3.0, 'c'),
            o('d', 'H2', 1500.0, -20.0, 0, 30.0, False, '', 'none', -1, 700, 0.4, 'e')]
    text = accuracy_integrated.h_precision(rows)
    assert 'right in 1 of 4' in text
    assert 'H1 at 4500 rpm read as pinion H = 0 (1)' in text
    assert 'H0 at 4500 rpm read as gear H = 0 (1)' in text  # right H, wrong shaft
    assert 'healthy at 1500 rpm read as gear H = 7 (1)' in text
    assert 'right in 1 of 1' in accuracy_integrated.h_precision(rows[:1])
