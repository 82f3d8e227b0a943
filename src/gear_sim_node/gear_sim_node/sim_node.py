"""ROS 2 node streaming the simulated pinion acceleration a_py as contract frames.

Publishes ``vibration/frames`` (LaserScan frames, stamps from the sample index),
``vibration/metadata`` (latched ground truth) and ``tacho/pinion_rpm``. Parameters are
declared with ranges; rpm, torque, spalled teeth, spall geometry and noise can be changed at
run time and take effect without a restart (rpm and torque ramp over
:data:`gear_sim_node.model.RAMP_S`).

Every parameter's default is the value in the package's ``config/sim.yaml`` (one source of
truth: a node started without ``--params-file`` runs as one started with that file).
``spalled_teeth`` takes an integer array (``-p spalled_teeth:=[0,2]``, the ROS way) or the
string form (``-p spalled_teeth:="'0,2'"``).
"""

from __future__ import annotations

import time

from diagnostic_msgs.msg import DiagnosticStatus
from rcl_interfaces.msg import (
    FloatingPointRange,
    IntegerRange,
    ParameterDescriptor,
    ParameterType,
    SetParametersResult,
)
from rclpy.clock import Clock, ClockType
from rclpy.event_handler import PublisherEventCallbacks
from rclpy.node import Node
from rclpy.timer import Timer
from sensor_msgs.msg import LaserScan
from std_msgs.msg import Float64

from gear_msgs_py.codec import FrameStamper, encode_frame
from gear_msgs_py.contract import (
    DEFAULT_CHANNEL,
    DEFAULT_FS_HZ,
    FRAMES_TOPIC,
    METADATA_TOPIC,
    TACHO_TOPIC,
)
from gear_msgs_py.metadata import metadata_to_status
from gear_msgs_py.node_config import load_ros_parameters, package_config_path
from gear_msgs_py.node_runner import run_node
from gear_msgs_py.qos import frames_qos, metadata_qos, tacho_qos
from gear_sim_node.model import (
    ModelConfigError,
    SimConfig,
    Simulator,
    SpallGeometry,
    load_config,
    parse_teeth,
)
from gear_sim_node.model.ground_truth import stream_metadata

__all__ = ['SimNode', 'main']


def _float(low: float, high: float, text: str, *, read_only: bool = False) -> ParameterDescriptor:
    return ParameterDescriptor(
        type=ParameterType.PARAMETER_DOUBLE, description=text, read_only=read_only,
        floating_point_range=[FloatingPointRange(from_value=low, to_value=high, step=0.0)])


def _int(low: int, high: int, text: str, *, read_only: bool = False) -> ParameterDescriptor:
    return ParameterDescriptor(
        type=ParameterType.PARAMETER_INTEGER, description=text, read_only=read_only,
        integer_range=[IntegerRange(from_value=low, to_value=high, step=1)])


def parameter_defaults() -> dict[str, object]:
    """The parameters of ``config/sim.yaml``: the node's defaults."""
    return load_ros_parameters(package_config_path('gear_sim_node', 'sim.yaml'), 'sim_node')


class SimNode(Node):
    """Streams the 6-DOF spalled-gear model at real time (or as fast as possible)."""

    def __init__(self, **kwargs: object) -> None:
        super().__init__('sim_node', **kwargs)
        d = parameter_defaults()
        descriptors = {
            'rpm': _float(10.0, 12000.0, 'pinion speed, rev/min'),
            'torque_nm': _float(
                0.0, 1000.0, 'input torque T_M on the pinion, N m (load T_L = T_M z_g / z_p)'),
            # Integer array or the string form: ROS passes [0,2] as an array.
            'spalled_teeth': ParameterDescriptor(
                dynamic_typing=True,
                description='spalled pinion teeth: integer array [0, 2] or string "0,2" '
                            '([] or "" = healthy)'),
            'spall_radius_m': _float(1e-5, 5e-3, 'pit radius r, m'),
            'spall_depth_m': _float(1e-5, 2e-3, 'pit depth h, m'),
            'spall_count': _int(1, 8, 'pits per tooth s'),
            'noise_std_ms2': _float(0.0, 1e4, 'sensor noise, m/s^2'),
            'chunk_size': _int(64, 65536, 'samples per frame'),
            'real_time': ParameterDescriptor(
                type=ParameterType.PARAMETER_BOOL,
                description='pace frames at wall-clock time (false: as fast as subscribed)'),
            'seed': _int(-1, 2**31 - 1, 'noise seed (-1: random)', read_only=True),
            'duration_s': _float(0.0, 1e7, 'stop after this much signal (0: run until '
                                 'interrupted)', read_only=True),
            'fs_hz': _float(DEFAULT_FS_HZ, DEFAULT_FS_HZ, 'sample rate, Hz (fixed)',
                            read_only=True),
            'model_config': ParameterDescriptor(
                type=ParameterType.PARAMETER_STRING, read_only=True,
                description='optional YAML with all model parameters (SimConfig fields)'),
        }
        missing = sorted(set(descriptors) - set(d))
        if missing:
            msg = f'config/sim.yaml lacks the parameters {missing}'
            raise ModelConfigError(msg)
        for name, descriptor in descriptors.items():
            value = d[name]
            if name == 'spalled_teeth' and isinstance(value, list) and not value:
                value = ''  # an empty YAML list has no type for ROS; '' means the same
            self.declare_parameter(name, value, descriptor)

        p = self._params()
        base = load_config(p['model_config']) if p['model_config'] else SimConfig()
        seed = None if p['seed'] < 0 else p['seed']
        torque = p['torque_nm']
        self._config = base.replace(
            rpm=p['rpm'], input_torque_nm=torque, load_torque_nm=torque * base.pair.gear_ratio,
            spalled_teeth=parse_teeth(p['spalled_teeth'], teeth=base.pair.pinion.teeth),
            spall=SpallGeometry(radius_m=p['spall_radius_m'], depth_m=p['spall_depth_m'],
                                count=p['spall_count'],
                                width_model=base.spall.width_model),
            noise_std_ms2=p['noise_std_ms2'], seed=seed, fs_hz=p['fs_hz'])
        self._sim = Simulator(self._config)
        self._chunk = int(p['chunk_size'])
        self._real_time = bool(p['real_time'])
        self._duration_samples = int(round(p['duration_s'] * self._config.fs_hz))
        self._errors = 0

        # No default event handlers: the executor walks every handler at every wake-up (as
        # for diag_node's publishers); the subscribers still log QoS mismatches.
        quiet = PublisherEventCallbacks(use_default_callbacks=False)
        self._frames = self.create_publisher(LaserScan, FRAMES_TOPIC, frames_qos(),
                                             event_callbacks=quiet)
        self._meta = self.create_publisher(DiagnosticStatus, METADATA_TOPIC, metadata_qos(),
                                           event_callbacks=quiet)
        self._tacho = self.create_publisher(Float64, TACHO_TOPIC, tacho_qos(),
                                            event_callbacks=quiet)
        self.add_on_set_parameters_callback(self._on_parameters)

        self._start_ns = self.get_clock().now().nanoseconds
        self._start_wall = time.monotonic()
        self._stamper = FrameStamper(self._config.fs_hz, self._start_ns, DEFAULT_CHANNEL)
        self._publish_metadata()
        self._timer = self._frame_timer()
        self._retime = False
        self.finished = False
        self.get_logger().info(
            f'sim_node streaming a_py at {self._config.fs_hz:.0f} Hz, rpm={self._config.rpm}, '
            f'spalled_teeth={list(self._config.spalled_teeth)}, chunk={self._chunk}, '
            f'real_time={self._real_time}')

    def _frame_timer(self) -> Timer:
        """Real time: one wake-up per chunk, on the steady clock, just after a chunk falls due.

        A chunk goes out when its last sample is due (its stamps come from the sample count,
        not from the wall clock). The timer is created just after a due time (the start, or a
        publication after a change of ``chunk_size`` or ``real_time``), and rcl keeps its grid
        (creation + k chunks, without drift, also after a late call), so it stays just behind
        the chunks' due times (start + k chunks, the same monotonic clock) and each wake-up
        finds one chunk due. Every wake-up costs the executor a wait-set rebuild: a 10-ms
        period took 8 % of a core at 4096-sample chunks, two wake-ups per chunk 5.8-6.5 %, one
        per chunk with the quiet publishers 4.2-4.7 % (20 s each, side by side, 2-3 runs of
        each). As fast as possible (``real_time`` false): a zero-period timer.
        """
        period = self._chunk / self._config.fs_hz if self._real_time else 0.0
        steady = Clock(clock_type=ClockType.STEADY_TIME)
        return self.create_timer(period, self._tick, clock=steady)

    def _params(self) -> dict[str, object]:
        names = ('rpm', 'torque_nm', 'spalled_teeth', 'spall_radius_m', 'spall_depth_m',
                 'spall_count', 'noise_std_ms2', 'chunk_size', 'real_time', 'seed',
                 'duration_s', 'fs_hz', 'model_config')
        return {n: self.get_parameter(n).value for n in names}

    def _publish_metadata(self) -> None:
        meta = stream_metadata(self._config, channel=DEFAULT_CHANNEL, start_ns=self._start_ns)
        self._meta.publish(metadata_to_status(meta, hardware_id='gear_sim_node',
                                              message='simulated ground truth'))

    def _on_parameters(self, params: list) -> SetParametersResult:  # type: ignore[type-arg]
        changes: dict[str, object] = {}
        spall = self._config.spall
        spall_changed = False
        try:
            for param in params:
                name, value = param.name, param.value
                if name == 'rpm':
                    changes['rpm'] = float(value)
                elif name == 'torque_nm':
                    changes['input_torque_nm'] = float(value)
                    changes['load_torque_nm'] = float(value) * self._config.pair.gear_ratio
                elif name == 'spalled_teeth':
                    changes['spalled_teeth'] = parse_teeth(
                        value, teeth=self._config.pair.pinion.teeth)
                elif name in ('spall_radius_m', 'spall_depth_m', 'spall_count'):
                    field = {'spall_radius_m': 'radius_m', 'spall_depth_m': 'depth_m',
                             'spall_count': 'count'}[name]
                    spall = SpallGeometry(**{**spall.__dict__, field: value})
                    spall_changed = True
                elif name == 'noise_std_ms2':
                    changes['noise_std_ms2'] = float(value)
                elif name == 'real_time':
                    self._real_time = bool(value)
                    self._retime = True
                elif name == 'chunk_size':
                    self._chunk = int(value)
                    self._retime = True
            if spall_changed:
                changes['spall'] = spall
            if changes:
                self._sim.update(**changes)
                self._config = self._sim.config
                self._publish_metadata()
        except (ModelConfigError, ValueError) as exc:
            self.get_logger().warning(f'rejected parameter change: {exc}')
            return SetParametersResult(successful=False, reason=str(exc))
        return SetParametersResult(successful=True)

    def _due(self) -> bool:
        if not self._real_time:
            return self._frames.get_subscription_count() > 0
        # Wall-clock time of the chunk's last sample, from the start and the sample index.
        last = self._sim.sample_index + self._chunk
        return time.monotonic() - self._start_wall >= last / self._config.fs_hz

    def _tick(self) -> None:
        budget = 8
        while budget and not self.finished and self._due():
            budget -= 1
            n = self._chunk
            if self._duration_samples:
                n = min(n, self._duration_samples - self._sim.sample_index)
            try:
                rpm = self._sim.current_rpm
                samples = self._sim.step(n)
                self._frames.publish(encode_frame(self._stamper.frame(samples)))
                self._tacho.publish(Float64(data=float(rpm)))
            except Exception as exc:  # noqa: BLE001 - a running node logs, counts, goes on
                self._errors += 1
                self.get_logger().error(f'simulation step failed ({self._errors}): {exc}')
                return
            if self._retime:
                # A new chunk length or pacing: the new timer's grid starts here, just after
                # the chunk just published fell due.
                self._retime = False
                self.destroy_timer(self._timer)
                self._timer = self._frame_timer()
            if self._duration_samples and self._sim.sample_index >= self._duration_samples:
                self.finished = True
                self.get_logger().info('duration reached, stopping')


def _spin_until_finished(node: SimNode) -> int:
    import rclpy

    while rclpy.ok() and not node.finished:
        rclpy.spin_once(node, timeout_sec=0.1)
    return 0


def main(args: list[str] | None = None) -> int:
    """Console script ``sim_node``; returns the exit code (see :mod:`gear_msgs_py.node_runner`)."""
    return run_node('sim_node', SimNode, args, spin=_spin_until_finished)


if __name__ == '__main__':
    import sys

    sys.exit(main())
