"""ROS parameter conventions of the diagnosis (no rclpy needed).

The bridge between ``config/diag.yaml`` / the node's parameters and
:class:`~gear_diag_node.dsp.config.DiagnosisConfig`.

The library (:mod:`gear_diag_node.dsp`) knows nothing of ROS. Two conventions live here, used by
``diag_node`` and ``gear-diag`` alike:

* ROS parameters cannot be null, so ``-1`` (any negative number) stands for ``None``
  ("automatic") in the fields of :data:`NONE_AS_MINUS_ONE`;
* a ROS parameter file nests the values under ``<node>: ros__parameters:``; the shipped one is
  found in the source tree or, installed, through the ament index.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping
from pathlib import Path
from typing import Any

from gear_diag_node.dsp.config import DiagnosisConfig, read_yaml_mapping

__all__ = ['NONE_AS_MINUS_ONE', 'config_from_parameter_file', 'config_from_parameters',
           'default_config_path', 'parameter_defaults', 'read_parameter_file']

#: DiagnosisConfig fields ROS cannot hold as None: a negative value stands for None.
NONE_AS_MINUS_ONE: tuple[str, ...] = ('rpm', 'fk_nlevel', 'fk_min_bandwidth_hz',
                                      'fk_max_frequency_hz')
_INT_FIELDS = ('fk_nlevel',)


def parameter_defaults() -> dict[str, object]:
    """ROS default of every :class:`DiagnosisConfig` field but ``fs_hz`` (from the frames).

    ``None`` becomes ``-1`` (``-1.0`` for a float field), families their
    ``NAME=ORDER@SHAFT`` text.
    """
    out: dict[str, object] = {}
    for f in dataclasses.fields(DiagnosisConfig):
        if f.name == 'fs_hz':
            continue
        default = f.default
        if f.name == 'families':
            default = [fam.spec() for fam in default]
        elif f.name == 'bearings':
            # ROS cannot declare an empty string array: one empty entry, ignored.
            default = list(default) or ['']
        elif default is None:
            default = -1 if f.name in _INT_FIELDS else -1.0
        out[f.name] = default
    return out


def config_from_parameters(values: Mapping[str, Any], **overrides: Any) -> DiagnosisConfig:
    """Build a :class:`DiagnosisConfig` from ROS parameter values, then ``overrides``.

    Negative values of the :data:`NONE_AS_MINUS_ONE` fields become ``None``; keys that are
    not fields (``window_s``...) are ignored.

    Raises
    ------
    DiagnosisError
        If ``fs_hz`` is missing or a value is out of its range.
    """
    kwargs: dict[str, Any] = {**values, **overrides}
    for key in NONE_AS_MINUS_ONE:
        v = kwargs.get(key)
        if v is not None and not isinstance(v, str | bool) and v < 0:
            kwargs[key] = None
    return DiagnosisConfig.from_mapping(kwargs)


def read_parameter_file(path: str | Path) -> dict[str, Any]:
    """Return the first ``ros__parameters`` mapping of a ROS parameter file (or a flat file).

    Raises
    ------
    DiagnosisError
        If the file cannot be read or holds no YAML mapping.
    """
    data = read_yaml_mapping(path)
    for value in data.values():
        if isinstance(value, dict) and 'ros__parameters' in value:
            return dict(value['ros__parameters'])
    return dict(data)


def config_from_parameter_file(path: str | Path, **overrides: Any) -> DiagnosisConfig:
    """Read a ROS parameter file such as ``config/diag.yaml`` (``-1``: automatic).

    Raises
    ------
    DiagnosisError
        If the file cannot be read or a value is out of its range.
    """
    return config_from_parameters(read_parameter_file(path), **overrides)


def default_config_path() -> Path:
    """``config/diag.yaml`` of the source tree, else of the installed package share.

    The lookup is the contract's (:func:`gear_msgs_py.node_config.package_config_path`, which
    also finds the nodes' other parameter files); when the file is nowhere, the source-tree
    path is returned so that the caller's ``is_file()`` check or read names it.
    """
    from gear_msgs_py.node_config import ConfigFileError, package_config_path

    try:
        return package_config_path('gear_diag_node', 'diag.yaml')
    except ConfigFileError:
        return Path(__file__).resolve().parents[1] / 'config' / 'diag.yaml'
