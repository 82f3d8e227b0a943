"""The shipped parameter files of the nodes: one source of truth for their defaults.

Each node package ships ``config/<node>.yaml`` (installed into ``share/<package>/config`` by
colcon and pip) in the ``ros__parameters`` layout that ``--params-file`` reads. The nodes
declare their parameters with the values of that file as defaults, so a node started without
``--params-file`` runs exactly as one started with it, and the file documents them.

No rclpy here: the nodes pass the values to ``declare_parameter`` themselves.
"""

from __future__ import annotations

import importlib.util
import sys
from pathlib import Path

from gear_msgs_py.errors import GearError

__all__ = ['ConfigFileError', 'load_ros_parameters', 'package_config_path']


class ConfigFileError(GearError, ValueError):
    """A shipped parameter file is missing or malformed."""


def package_config_path(package: str, filename: str) -> Path:
    """Path of ``config/<filename>`` of ``package``: source tree, ament share or prefix share.

    Parameters
    ----------
    package : str
        ament_python package name, e.g. ``'gear_sim_node'``.
    filename : str
        File under the package's ``config/`` directory, e.g. ``'sim.yaml'``.

    Raises
    ------
    ConfigFileError
        If the file is in none of the places a source checkout, a colcon install or a pip
        install puts it (all of them are named in the message).
    """
    candidates: list[Path] = []
    spec = importlib.util.find_spec(package)
    if spec is not None and spec.origin is not None:
        # Source tree / editable install: src/<package>/<package>/__init__.py.
        candidates.append(Path(spec.origin).resolve().parents[1] / 'config' / filename)
        if candidates[-1].is_file():
            return candidates[-1]
    try:
        from ament_index_python.packages import get_package_share_directory
    except ImportError:
        pass
    else:
        try:
            share = Path(get_package_share_directory(package))
        except (LookupError, ValueError, OSError):  # not installed, or no AMENT_PREFIX_PATH
            pass
        else:
            candidates.append(share / 'config' / filename)
            if candidates[-1].is_file():
                return candidates[-1]
    candidates.append(Path(sys.prefix) / 'share' / package / 'config' / filename)
    if candidates[-1].is_file():
        return candidates[-1]
    tried = ', '.join(str(p) for p in candidates)
    msg = f'config/{filename} of package {package!r} not found (looked in: {tried})'
    raise ConfigFileError(msg)


def load_ros_parameters(path: str | Path, node_name: str | None = None) -> dict[str, object]:
    """The ``ros__parameters`` of a parameter file, for ``/**`` and (if given) ``node_name``.

    Parameters
    ----------
    path : str or pathlib.Path
        YAML in the ``--params-file`` layout.
    node_name : str, optional
        Node whose own section is merged over the ``/**`` one.

    Raises
    ------
    ConfigFileError
        If the file cannot be read or has no ``ros__parameters`` mapping.
    """
    import yaml

    from gear_msgs_py.yaml_io import safe_load

    path = Path(path)
    try:
        data = safe_load(path.read_text(encoding='utf-8'))
    except (OSError, UnicodeDecodeError, yaml.YAMLError) as exc:
        msg = f'cannot read parameter file {str(path)!r}: {exc}'
        raise ConfigFileError(msg) from exc
    if not isinstance(data, dict):
        msg = f'parameter file {str(path)!r} is not a mapping of node names'
        raise ConfigFileError(msg)
    out: dict[str, object] = {}
    for key in ('/**', node_name):
        if key is None or key not in data:
            continue
        section = data[key]
        params = section.get('ros__parameters') if isinstance(section, dict) else None
        if not isinstance(params, dict):
            msg = f'parameter file {str(path)!r}: {key!r} has no ros__parameters mapping'
            raise ConfigFileError(msg)
        out.update(params)
    if not out:
        msg = f'parameter file {str(path)!r} has no ros__parameters for /** or {node_name!r}'
        raise ConfigFileError(msg)
    return out
