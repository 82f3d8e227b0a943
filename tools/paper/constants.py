"""Settings of the reproduction and the paper's own numbers (quoted, never computed)."""

from __future__ import annotations

from pathlib import Path
from typing import Any

REPO = Path(__file__).resolve().parents[2]
DIAG_YAML = REPO / 'src' / 'gear_diag_node' / 'config' / 'diag.yaml'
DEFAULT_OUT = REPO / 'docs' / 'paper'
FS_HZ = 65536.0  # Section 4: B&K 3560C at 65,536 Hz, 1 s records
RPM = 1500.0
SEED = 20260613
# Spalled pinion teeth for each case; tooth 0 enters contact at t = 0.
CASES: dict[str, tuple[int, ...]] = {
    'healthy': (), 'single': (0,), 'H0': (0, 1), 'H1': (0, 2), 'H2': (0, 3)}
CASE_TITLE = {'healthy': 'healthy pinion (Figs. 7, 10)',
              'single': 'single spalled tooth (Figs. 8, 11)',
              'H0': 'adjacent spalled teeth, H = 0 (Figs. 9, 12)',
              'H1': 'two spalled teeth, H = 1 (Figs. 13, 15)',
              'H2': 'two spalled teeth, H = 2 (Figs. 14, 16)'}
SPEEDS_RPM = (1500.0, 3000.0, 4500.0)
N_SB_MAX = 5  # sidebands n f_m +- f_s, n = 1..N_SB_MAX, for the headline maximum (our choice)
N_SB_PLOT = 12  # ... and the range shown per harmonic
METHOD_FIG = {'vmd-fk': 'Fig. 22(b)', 'fk': 'Fig. 23', 'emd-fk': 'Fig. 24'}

#: The paper's own numbers (quoted; never computed).
PAPER: dict[str, Any] = {
    'impulse_spacing_s': {'H0': 0.0025, 'H1': 0.005, 'H2': 0.0075},
    'impulse_period_s': 0.04,
    'shaft_hz': 25.0,
    'mesh_hz': 400.0,
    'sideband_max': {'H0': 0.019, 'H1': 0.015, 'H2': 0.011},
    'table2': {  # rpm: (RMS SIM, RMS EXPM, kurtosis SIM, kurtosis EXPM, S_a SIM, S_a EXPM)
        1500.0: (1.225, 5.573, 10.376, 3.189, 17.098, 3.328),
        3000.0: (1.857, 9.132, 6.452, 2.927, 5.336, 3.065),
        4500.0: (15.912, 17.877, 2.410, 3.107, 2.565, 3.230)},
    'fk_center_hz': 20992.0,
    'fk_bandwidth_hz': 1024.0,
    'vmd_fk_lines_hz': (26.05, 50.09, 76.14, 102.19, 126.24),
    'harmonics_visible': {'vmd-fk': 5, 'fk': 1, 'emd-fk': 2},
    'imfs_above': (2,),
    'corr_threshold': 0.6,
    'vmd_K': 7,
    'vmd_alpha': 2000.0,
    'envelope_range_hz': 500.0,
}

#: Tolerances of the verdicts (ours against the paper's), stated on the page.
TOL = {
    'spacing_frac_tm': 0.1,      # impulse/dip spacing within 0.1 t_m of (H + 1) t_m
    'period_rel': 0.01,          # impulse period within 1 %
    'value_rel_reproduced': 0.25,  # a dimensionless value within 25 %: reproduced
    'value_rel_partly': 1.0,       # within a factor 2: partly
    'sideband_over_healthy': 100.0,  # a spall's sideband stands 100x above the healthy level
    'healthy_non_mesh_rel': 1e-3,  # healthy: non-mesh lines 60 dB below the largest mesh line
    'spike_ratio': 1.5,            # raw a_py: a spalled tooth's mesh-period peak 1.5x the others
    'visible_change': 0.1,         # ... or at least changed by 10 % (partly)
}
#: Control sample rate with a whole number of samples per mesh period at 1500 rpm (160).
FS_CONTROL_HZ = 64000.0

Verdict = str
REPRODUCED, PARTLY, NOT_REPRODUCED = 'reproduced', 'partly', 'not reproduced'
