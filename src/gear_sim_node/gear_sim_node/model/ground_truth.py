"""Ground-truth metadata of a simulated record, in the keys of :mod:`gear_msgs_py.metadata`.

One description serves every output of the simulator: ``gear-sim synth`` (bag or
``meta.json``), the catalog bags of ``tools/make_bags.py`` and the latched metadata of
``sim_node``.
"""

from __future__ import annotations

from gear_msgs_py import metadata as keys
from gear_msgs_py.contract import UNIT
from gear_sim_node.model.params import SimConfig

__all__ = ['metadata_for', 'stream_metadata']


def metadata_for(config: SimConfig) -> dict[str, object]:
    """Operating point, gear pair, spalls and noise of ``config`` (no frame-format keys).

    ``h`` is ``None`` (written empty) unless exactly two teeth are spalled; ``seed`` is
    ``None`` when the noise is not seeded.
    """
    return {
        keys.SOURCE: 'simulated',
        keys.NOMINAL_RPM: float(config.rpm),
        keys.TEETH_PINION: int(config.pair.pinion.teeth),
        keys.TEETH_GEAR: int(config.pair.gear.teeth),
        keys.SPALLED_TEETH: tuple(int(t) for t in config.spalled_teeth),
        keys.H: config.h_healthy_between,
        'input_torque_nm': float(config.input_torque_nm),
        'load_torque_nm': float(config.load_torque_nm),
        'spall_radius_m': float(config.spall.radius_m),
        'spall_depth_m': float(config.spall.depth_m),
        'spall_count': int(config.spall.count),
        'noise_std_ms2': float(config.noise_std_ms2),
        'seed': config.seed,
    }


def stream_metadata(config: SimConfig, *, channel: str, start_ns: int) -> dict[str, object]:
    """:func:`metadata_for` plus what a live stream states itself: rate, channel, unit, start."""
    return {**metadata_for(config), keys.FS_HZ: float(config.fs_hz), keys.CHANNEL: channel,
            keys.UNIT_KEY: UNIT, keys.START_NS: int(start_ns)}
