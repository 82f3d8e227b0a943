"""The model the measurement is compared with: configured from the input's metadata.

Base: a ``SimConfig`` YAML (``--model``) or, without one, the paper's Table 1 pair. The
measurement then sets what it knows: pinion speed (``rpm``), tooth counts, input torque and
sample rate. When the tooth counts differ from the base configuration's, the wheel bodies
are rescaled as solid steel discs of the new pitch radius (mass and inertia follow the teeth;
module, face width, bearings, damping stay), and the assumption is stated.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path

from gear_model_gap.errors import ModelGapError
from gear_sim_node.model import ModelConfigError, SimConfig, Simulator, load_config

__all__ = ['RigModel', 'rig_model']

STEEL_DENSITY_KG_M3 = 7850.0


@dataclass(frozen=True)
class RigModel:
    """The base model of a compared rig and where each of its values came from.

    Attributes
    ----------
    config : SimConfig
        Model configuration (duration set by the workflow).
    sources : tuple of str
        One line per value taken from the input, the YAML or a default.
    """

    config: SimConfig
    sources: tuple[str, ...]

    @property
    def pinion_hz(self) -> float:
        """Pinion rate, Hz."""
        return self.config.rpm / 60.0


def _disc(teeth: int, module_m: float, width_m: float, bore_m: float) -> tuple[float, float]:
    r = 0.5 * teeth * module_m
    mass = STEEL_DENSITY_KG_M3 * math.pi * (r * r - bore_m * bore_m) * width_m
    return mass, 0.5 * mass * (r * r + bore_m * bore_m)


def _fewest_substeps(config: SimConfig) -> SimConfig:
    for s in (config.substeps, 1, 2, 3, 4, 6, 8, 12, 16):
        candidate = config.replace(substeps=s)
        try:
            Simulator(candidate.replace(settle_s=0.0, duration_s=0.0))
        except ModelConfigError:
            continue
        return candidate
    msg = f'rpm={config.rpm} cannot be simulated at fs_hz={config.fs_hz} with <= 16 substeps'
    raise ModelGapError(msg)


def rig_model(*, fs_hz: float, rpm: float | None, teeth_pinion: int | None = None,
              teeth_gear: int | None = None, torque_nm: float | None = None,
              model_yaml: str | Path | None = None,
              metadata: Mapping[str, str] | None = None) -> RigModel:
    """Configure the model to a measurement.

    Parameters
    ----------
    fs_hz : float
        Sample rate of the measurement, Hz.
    rpm : float or None
        Pinion speed, rev/min (None: the YAML's or Table 1's).
    teeth_pinion, teeth_gear : int, optional
        Tooth counts of the measured pair.
    torque_nm : float, optional
        Input (pinion) torque, N m; the load torque balances it (T_L = T_M z_g / z_p).
    model_yaml : path, optional
        ``SimConfig`` YAML of the rig (default: Table 1 of the paper).
    metadata : mapping, optional
        Bag metadata, consulted for ``input_torque_nm`` when ``torque_nm`` is None.

    Raises
    ------
    ModelGapError
        If the YAML cannot be read or the resulting configuration is invalid.
    """
    sources = []
    try:
        if model_yaml is not None:
            base = load_config(model_yaml)
            sources.append(f'model: {model_yaml}')
        else:
            base = SimConfig()
            sources.append('model: Table 1 of the paper (default; give --model for a rig)')
        pair = base.pair
        # The model's own sensor noise (the YAML's noise_std_ms2) is kept, with a fixed
        # seed: the fits then see the same realisation at every trial.
        changes: dict[str, object] = {'fs_hz': float(fs_hz), 'seed': 1}
        sources.append(f'fs {fs_hz:g} Hz: input')
        if rpm is not None:
            changes['rpm'] = float(rpm)
            sources.append(f'speed {rpm:g} rpm: input')
        else:
            sources.append(f'speed {base.rpm:g} rpm: model default (not in the input)')
        zp = int(teeth_pinion) if teeth_pinion is not None else pair.pinion.teeth
        zg = int(teeth_gear) if teeth_gear is not None else pair.gear.teeth
        if (zp, zg) != (pair.pinion.teeth, pair.gear.teeth):
            mp, ip = _disc(zp, pair.module_m, pair.face_width_m, pair.pinion.bore_radius_m)
            mg, ig = _disc(zg, pair.module_m, pair.face_width_m, pair.gear.bore_radius_m)
            pair = dataclasses.replace(
                pair,
                pinion=dataclasses.replace(pair.pinion, teeth=zp, mass_kg=mp, inertia_kgm2=ip),
                gear=dataclasses.replace(pair.gear, teeth=zg, mass_kg=mg, inertia_kgm2=ig))
            sources.append(f'teeth {zp}/{zg}: input; wheel bodies recomputed as steel discs '
                           f'(module {pair.module_m * 1e3:g} mm, face width '
                           f'{pair.face_width_m * 1e3:g} mm from the model)')
            changes['spalled_teeth'] = tuple(t for t in base.spalled_teeth if t < zp)
        else:
            sources.append(f'teeth {zp}/{zg}: {"input" if teeth_pinion else "model"}')
        changes['pair'] = pair
        t_in = torque_nm
        if t_in is None and metadata is not None:
            text = str(metadata.get('input_torque_nm', '')).strip()
            t_in = float(text) if text else None
        if t_in is not None:
            changes['input_torque_nm'] = float(t_in)
            changes['load_torque_nm'] = float(t_in) * zg / zp
            sources.append(f'torque {t_in:g} N m: input')
        else:
            sources.append(f'torque {base.input_torque_nm:g} N m: model (not in the input)')
        config = _fewest_substeps(base.replace(**changes))
    except (ModelConfigError, ValueError, OSError) as exc:
        if isinstance(exc, ModelGapError):
            raise
        msg = f'model configuration: {exc}'
        raise ModelGapError(msg) from exc
    if config.spalled_teeth:
        sources.append(f'spalled teeth {list(config.spalled_teeth)}: model')
    return RigModel(config=config, sources=tuple(sources))
