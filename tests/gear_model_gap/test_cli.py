"""gear-model-gap command: file inputs with --fs/--rpm/teeth, --json object, --out report."""

import json

import numpy as np
import pytest

from gear_model_gap.cli import build_parser, command
from gear_sim_node.model import SimConfig, simulate

RIG = ['--fs', '65536', '--rpm', '4500', '--teeth-pinion', '16', '--teeth-gear', '24']


@pytest.fixture(scope='module')
def npy(tmp_path_factory):
    path = tmp_path_factory.mktemp('gap') / 'a_py.npy'
    np.save(path, simulate(SimConfig(rpm=4500.0, duration_s=1.5)).a_py)
    return path


def test_json_prints_the_report_object_and_the_models_own_output_has_no_gap(npy, capsys):
    rc = command(build_parser().parse_args(['--measured', str(npy), *RIG, '--json']))
    assert rc == 0
    obj = json.loads(capsys.readouterr().out)
    for key in ('gap_initial', 'gap_final', 'steps', 'unexplained', 'verdict'):
        assert key in obj
    assert obj['steps'] == []
    assert obj['gap_final'] < 1.0
    assert obj['verdict'].startswith('no missing effect found')


def test_out_writes_the_markdown_json_and_plots(npy, tmp_path, capsys):
    out = tmp_path / 'rep'
    assert command(build_parser().parse_args([str(npy), *RIG, '--out', str(out)])) == 0
    for name in ('report.md', 'report.json', 'spectra.png', 'views.png', 'gap.png'):
        assert (out / name).is_file(), name
    assert 'Verdict' in (out / 'report.md').read_text(encoding='utf-8')
    assert 'no missing effect found' in capsys.readouterr().out


def test_a_file_without_a_sample_rate_is_refused_naming_the_flag(npy, capsys):
    rc = command(build_parser().parse_args([str(npy), '--rpm', '4500']))
    assert rc == 2
    assert '--fs HZ' in capsys.readouterr().err


def test_a_file_without_tooth_counts_is_refused_naming_the_flags(npy, capsys):
    rc = command(build_parser().parse_args([str(npy), '--fs', '65536', '--rpm', '4500']))
    assert rc == 2
    assert '--teeth-pinion' in capsys.readouterr().err


def test_no_input_is_refused(capsys):
    assert command(build_parser().parse_args([])) == 2
    assert 'no measured record' in capsys.readouterr().err
