"""Spreading a fleet over machines with DDS discovery settings only (issue 12, target 6).

The README's "Beyond one machine" recipe uses nothing but the environment that Jazzy's rcl
reads (``ROS_DOMAIN_ID``, ``ROS_AUTOMATIC_DISCOVERY_RANGE``, ``ROS_STATIC_PEERS``); no code
of the suite changes. Checked here on loopback, with the real ``diag_node`` and a separate
probe process that lists the nodes it discovers:

* two ROS domains do not see each other (a fleet split into groups by ``ROS_DOMAIN_ID``);
* ``ROS_STATIC_PEERS=127.0.0.1`` with the LOCALHOST range still connects (the form a
  multi-machine fleet uses, with the other machines' addresses in the list);
* and a positive control in one domain with no peers.
"""

from __future__ import annotations

import subprocess
import sys

import pytest

PROBE = r'''
import sys, time
import rclpy
rclpy.init()
node = rclpy.create_node('fleet_discovery_probe')
deadline = time.monotonic() + float(sys.argv[1])
seen = False
while time.monotonic() < deadline and not seen:
    rclpy.spin_once(node, timeout_sec=0.2)
    seen = ('diag_node', '/' + sys.argv[2]) in node.get_node_names_and_namespaces()
print('SEEN' if seen else 'NOT SEEN', flush=True)
node.destroy_node()
rclpy.try_shutdown()
'''


def _probe(env: dict[str, str], namespace: str, wait_s: float) -> bool:
    out = subprocess.run([sys.executable, '-c', PROBE, str(wait_s), namespace], env=env,
                         capture_output=True, text=True, timeout=wait_s + 60.0)
    assert out.returncode == 0, out.stderr[-2000:]
    return out.stdout.strip().endswith('SEEN') and 'NOT SEEN' not in out.stdout


@pytest.mark.parametrize(('probe_env', 'expected'), [
    ({}, True),  # same domain, LOCALHOST: the control
    ({'ROS_DOMAIN_ID': 'other'}, False),  # another domain: invisible
], ids=['same-domain', 'other-domain'])
def test_a_ros_domain_separates_gearbox_groups_and_only_that(start_process, ros_env, venv_bin,
                                                             probe_env, expected):
    ns = 'fleet_box'
    diag = start_process([venv_bin / 'diag_node', '--ros-args', '-r', f'__ns:=/{ns}'])
    assert diag.proc.poll() is None
    env = dict(ros_env)
    if probe_env.get('ROS_DOMAIN_ID') == 'other':
        # 101..200: outside the 1..100 the test fixtures hand out, so no other test is there
        env['ROS_DOMAIN_ID'] = str(101 + (int(ros_env['ROS_DOMAIN_ID']) + 50) % 100)
    # 8 s is far beyond the < 1 s that discovery takes on loopback (the control passes)
    assert _probe(env, ns, 8.0 if not expected else 45.0) is expected


def test_static_peers_on_loopback_connect_with_the_localhost_range(start_process, ros_env,
                                                                   venv_bin):
    peers = {'ROS_STATIC_PEERS': '127.0.0.1', 'ROS_AUTOMATIC_DISCOVERY_RANGE': 'LOCALHOST'}
    ns = 'fleet_peer_box'
    diag = start_process([venv_bin / 'diag_node', '--ros-args', '-r', f'__ns:=/{ns}'],
                         extra_env=peers)
    assert diag.proc.poll() is None
    assert _probe({**ros_env, **peers}, ns, 45.0)
