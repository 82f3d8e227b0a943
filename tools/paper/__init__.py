"""Reproduce the figures and tables of Shi et al. with this suite, side by side with the paper's.

Writes ``docs/paper/README.md`` (one Markdown page) and ``docs/paper/*.png``:

* TVMS of the healthy, single-spall and double-spall (H = 0, 1, 2) pinions (Figs. 7-9, 13-14);
* simulated a_py and its spectrum for the same cases (Figs. 10-12, 15-16), with the
  (H + 1) t_m impulse spacing and the pinion-rate sidebands marked;
* Table 2 (RMS, kurtosis, S_a at 1500/3000/4500 rpm) beside the paper's SIM and EXPM columns;
* the diagnosis of Section 5 (VMD K = 7, alpha = 2000; IMF correlations; Fast Kurtogram;
  envelope spectra of VMD-FK, FK and EMD-FK; Figs. 19-24) on the noise-free simulated signal
  and on it plus Gaussian noise at the SNR that makes its kurtosis the paper's measured one
  (Table 2, EXPM, 1500 rpm), with an SNR sweep for white and band-limited noise;
* a table of every quantitative claim of the paper with our value and a verdict computed
  from our numbers (reproduced / partly / not reproduced).

Every number on the page is computed here at run time from the public APIs of
``gear_sim_node.model`` and ``gear_diag_node.dsp.pipeline``; the only literals are the paper's
own values (``PAPER``), quoted as such, and the tolerances of the verdicts (``TOL``), stated on
the page. Nothing here tunes the model or the pipeline.

Usage: python tools/make_paper.py [--out DIR] [--quick] [--no-progress]

``--quick`` simulates and diagnoses 0.2 s records (5 revolutions) with two noisy records
(for the test); the default uses the paper's 1 s records (about 40 s of CPU in all).
Records are whole revolutions at every speed, so every pinion-order line falls on a
spectral bin.

Modules: :mod:`constants` (settings, the paper's numbers, tolerances), :mod:`measurements`
(pure functions and verdict rules), :mod:`compute` (the simulations and diagnoses, typed
records), :mod:`figures`, :mod:`claims` (typed :class:`~claims.Claim` records), :mod:`page`,
:mod:`runner` (``run`` and ``main``).
"""
