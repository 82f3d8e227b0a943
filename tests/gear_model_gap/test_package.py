"""The gear_model_gap package: rclpy-free, depends on the simulator and the diagnosis library."""

import subprocess
import sys
import xml.etree.ElementTree as ET
from pathlib import Path

PACKAGE = Path(__file__).resolve().parents[2] / 'src' / 'gear_model_gap'


def test_the_library_and_the_cli_import_without_rclpy():
    code = ('import sys; import gear_model_gap.workflow, gear_model_gap.cli, '
            'gear_model_gap.report; '
            "assert 'rclpy' not in sys.modules, sorted(m for m in sys.modules if 'rcl' in m)")
    subprocess.run([sys.executable, '-c', code], check=True)


def test_package_xml_declares_the_simulator_and_the_diagnosis_library():
    root = ET.parse(PACKAGE / 'package.xml').getroot()
    assert root.get('format') == '3'
    deps = {e.text for e in root.iter('exec_depend')}
    assert {'gear_sim_node', 'gear_diag_node', 'gear_msgs_py'} <= deps


def test_features_use_the_diagnosis_librarys_statistics_and_envelope():
    import gear_diag_node.dsp.envelope as envelope
    import gear_diag_node.dsp.stats as stats
    import gear_model_gap.features as features

    assert features.kurtosis is stats.kurtosis
    assert features.sa is stats.sa
    assert features.bandpass_analytic is envelope.bandpass_analytic
    assert features.envelope_spectrum is envelope.envelope_spectrum
