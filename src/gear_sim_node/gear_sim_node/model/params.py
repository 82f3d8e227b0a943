"""Parameters of the spalled-gear model (Table 1 of the paper), SI units throughout.

Every value has a default taken from Table 1 of Shi et al. or stated (and argued) in
``docs/model.md`` where the paper leaves it open. All dataclasses are frozen; build changed
copies with :func:`dataclasses.replace` or :meth:`SimConfig.replace`. A configuration maps to
and from nested plain dictionaries (:meth:`SimConfig.to_dict`, :meth:`SimConfig.from_dict`), so
it can live in a YAML file (:func:`load_config`).
"""

from __future__ import annotations

import dataclasses
import math
import operator
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, TypeVar

from gear_sim_node.model.errors import ModelConfigError

__all__ = [
    'BearingParams',
    'ExtensionParams',
    'GearPairParams',
    'GearParams',
    'SimConfig',
    'SpallGeometry',
    'load_config',
    'parse_teeth',
]

_T = TypeVar('_T')


def _check_range(name: str, value: object, low: float, high: float, *,
                 low_open: bool = False, high_open: bool = False) -> float:
    """Return ``value`` as float or raise :class:`ModelConfigError` naming field and range."""
    try:
        number = float(value)  # type: ignore[arg-type]
    except (TypeError, ValueError) as exc:
        msg = f'{name}={value!r} is not a number (expected {low} .. {high})'
        raise ModelConfigError(msg) from exc
    bad_low = number <= low if low_open else number < low
    bad_high = number >= high if high_open else number > high
    if not math.isfinite(number) or bad_low or bad_high:
        lo = '(' if low_open else '['
        hi = ')' if high_open else ']'
        msg = f'{name}={value!r} is outside the expected range {lo}{low}, {high}{hi}'
        raise ModelConfigError(msg)
    return number


def _check_int(name: str, value: object, low: int, high: int) -> int:
    try:
        number = operator.index(value)  # type: ignore[arg-type]
    except TypeError as exc:
        msg = f'{name}={value!r} is not an integer (expected {low} .. {high})'
        raise ModelConfigError(msg) from exc
    if not low <= number <= high:
        msg = f'{name}={value!r} is outside the expected range [{low}, {high}]'
        raise ModelConfigError(msg)
    return number


@dataclass(frozen=True)
class BearingParams:
    """Isotropic support of one shaft (both bearings lumped, assumption (1) of Section 3).

    Parameters
    ----------
    stiffness_n_per_m : float
        Radial stiffness k_b in N/m (Table 1: 3.5e9 for both shafts).
    damping_ns_per_m : float
        Radial viscous damping c_b in N s/m (Table 1: 4.86e3 pinion, 6.16e3 gear).
    """

    stiffness_n_per_m: float = 3.5e9
    damping_ns_per_m: float = 4.86e3

    def __post_init__(self) -> None:
        _check_range('stiffness_n_per_m', self.stiffness_n_per_m, 1e5, 1e12)
        _check_range('damping_ns_per_m', self.damping_ns_per_m, 0.0, 1e7)


@dataclass(frozen=True)
class GearParams:
    """One wheel: standard full-depth involute teeth (no profile shift).

    Parameters
    ----------
    teeth : int
        Number of teeth z.
    mass_kg : float
        Mass of the wheel body in kg.
    inertia_kgm2 : float
        Polar mass moment of inertia in kg m^2.
    bore_radius_m : float
        Radius of the bore (shaft seat) in m, used by Sainsot's fillet-foundation
        coefficients (Eq. 5) through h_f = r_f / r_int. Not in Table 1; 10 mm is the default
        of the PHM-BGU public model and fits the FZG test shafts.
    bearing : BearingParams
        Support of this wheel's shaft.
    """

    teeth: int = 16
    mass_kg: float = 0.676
    inertia_kgm2: float = 0.000407
    bore_radius_m: float = 0.010
    bearing: BearingParams = field(default_factory=BearingParams)

    def __post_init__(self) -> None:
        _check_int('teeth', self.teeth, 8, 400)
        _check_range('mass_kg', self.mass_kg, 0.0, 1e4, low_open=True)
        _check_range('inertia_kgm2', self.inertia_kgm2, 0.0, 1e3, low_open=True)
        _check_range('bore_radius_m', self.bore_radius_m, 0.0, 10.0, low_open=True)


def _default_gear() -> GearParams:
    return GearParams(teeth=24, mass_kg=1.084, inertia_kgm2=0.001168,
                      bearing=BearingParams(damping_ns_per_m=6.16e3))


@dataclass(frozen=True)
class GearPairParams:
    """The gear pair of Table 1 plus the model choices the paper leaves open.

    Parameters
    ----------
    pinion, gear : GearParams
        The driving pinion (16 teeth) and the driven gear (24 teeth).
    module_m : float
        Module m in m (4.5 mm).
    pressure_angle_deg : float
        Standard pressure angle alpha_0 in degrees (20).
    face_width_m : float
        Face width B in m (14 mm).
    youngs_modulus_pa : float
        E in Pa (2.06e5 N/mm^2 = 2.06e11 Pa).
    poisson_ratio : float
        nu (0.3).
    addendum_coeff, dedendum_coeff : float
        Addendum and dedendum in modules (1.0 and 1.25, ISO 53 basic rack).
    mesh_damping_ratio : float
        zeta of the mesh damping c_m = 2 zeta sqrt(k_m m_e) (paper: "mentioned in [48]").
    line_of_action_angle_deg : float
        phi_pg of Eq. 11, angle of the line of action from the x axis. 90 puts y along the line
        of action, so a_py is the acceleration "in the direction of the meshing line". With the
        isotropic bearings of Eq. 11 the output along the line of action does not depend on
        it (the model integrates that direction only, :mod:`.dynamics`); it names the axes.
    te_amplitude_m : float
        Delta f'_ic of Eqs. 13-14 in m (see docs/model.md for the ISO 1328 argument).
    te_phase_rad : float
        phi of Eq. 13.
    """

    pinion: GearParams = field(default_factory=GearParams)
    gear: GearParams = field(default_factory=_default_gear)
    module_m: float = 4.5e-3
    pressure_angle_deg: float = 20.0
    face_width_m: float = 14e-3
    youngs_modulus_pa: float = 2.06e11
    poisson_ratio: float = 0.3
    addendum_coeff: float = 1.0
    dedendum_coeff: float = 1.25
    mesh_damping_ratio: float = 0.07
    line_of_action_angle_deg: float = 90.0
    te_amplitude_m: float = 2.0e-6
    te_phase_rad: float = 0.0

    def __post_init__(self) -> None:
        _check_range('module_m', self.module_m, 1e-4, 0.1)
        _check_range('pressure_angle_deg', self.pressure_angle_deg, 10.0, 35.0)
        _check_range('face_width_m', self.face_width_m, 1e-4, 1.0)
        _check_range('youngs_modulus_pa', self.youngs_modulus_pa, 1e9, 1e13)
        _check_range('poisson_ratio', self.poisson_ratio, 0.0, 0.5, high_open=True)
        _check_range('addendum_coeff', self.addendum_coeff, 0.5, 1.5)
        _check_range('dedendum_coeff', self.dedendum_coeff, 1.0, 1.6)
        _check_range('mesh_damping_ratio', self.mesh_damping_ratio, 0.0, 1.0)
        _check_range('line_of_action_angle_deg', self.line_of_action_angle_deg, -360.0, 360.0)
        _check_range('te_amplitude_m', self.te_amplitude_m, 0.0, 1e-3)
        _check_range('te_phase_rad', self.te_phase_rad, -100.0, 100.0)

    @property
    def gear_ratio(self) -> float:
        """z_gear / z_pinion."""
        return self.gear.teeth / self.pinion.teeth


@dataclass(frozen=True)
class SpallGeometry:
    """Circular spalls of Eqs. 8-10: ``count`` flat-bottomed pits on one tooth flank.

    Parameters
    ----------
    radius_m : float
        r, radius of each pit in m (0.75 mm).
    depth_m : float
        h, depth of each pit in m (1 mm).
    count : int
        s, number of pits side by side across the face width (3).
    center_offset_m : float
        Position of the pit centres along the involute flank, as arc length from the pitch
        point in m (0: centred on the pitch line, as in the paper; positive towards the tip).
    width_model : {'loaded-width', 'paper'}
        ``'paper'``: Eqs. 8-10 as printed, i.e. the pits shorten the Hertzian contact line
        (Eq. 6 with B - s dB) and weaken the pitted slices (Eqs. 9-10). ``'loaded-width'``
        (default): in addition, while the contact line crosses the pits the load is carried
        by the remaining width B - s dB only, so every tooth term of that pair (Eqs. 1, 5)
        scales with B / (B - s dB), as in Chaari et al. (2008). See docs/model.md.
    """

    radius_m: float = 0.75e-3
    depth_m: float = 1.0e-3
    count: int = 3
    center_offset_m: float = 0.0
    width_model: str = 'loaded-width'

    def __post_init__(self) -> None:
        _check_range('radius_m', self.radius_m, 0.0, 0.05, low_open=True)
        _check_range('depth_m', self.depth_m, 0.0, 0.05, low_open=True)
        _check_int('count', self.count, 1, 100)
        _check_range('center_offset_m', self.center_offset_m, -0.05, 0.05)
        if self.width_model not in ('loaded-width', 'paper'):
            msg = (f"width_model={self.width_model!r} is not one of 'loaded-width', 'paper'")
            raise ModelConfigError(msg)


@dataclass(frozen=True)
class ExtensionParams:
    """Physical effects beyond the paper, all off by default (see :mod:`.excitation`).

    Parameters
    ----------
    eccentricity_m : float
        Geometric eccentricity of the pinion in m; adds e_ecc sin(theta_p) to the mesh
        displacement excitation along the line of action.
    eccentricity_phase_rad : float
        Phase of that term.
    speed_fluctuation : float
        Relative amplitude of a once-per-revolution speed ripple (0.01 = 1 %).
    transfer_path_hz : float
        0 (off) or the natural frequency of a second-order mesh-to-sensor transfer path
        applied to the output (a pedestal resonance).
    transfer_path_damping : float
        Damping ratio of that resonance.
    te_harmonics_m : tuple of float
        Amplitudes in m of the 2x, 3x, ... mesh harmonics of the transmission error (profile
        deviations beyond Eq. 13), see :mod:`.effects_te_harmonics`; empty = off.
    runout_modulation : float
        Depth m of the once-per-turn amplitude modulation of the mesh transmission error by
        pinion run-out (sidebands (m/2)^2 re each mesh line), see
        :mod:`.effects_runout_modulation`; 0 = off.
    """

    eccentricity_m: float = 0.0
    eccentricity_phase_rad: float = 0.0
    speed_fluctuation: float = 0.0
    transfer_path_hz: float = 0.0
    transfer_path_damping: float = 0.05
    te_harmonics_m: tuple[float, ...] = ()
    runout_modulation: float = 0.0

    def __post_init__(self) -> None:
        _check_range('eccentricity_m', self.eccentricity_m, 0.0, 1e-3)
        _check_range('eccentricity_phase_rad', self.eccentricity_phase_rad, -100.0, 100.0)
        _check_range('speed_fluctuation', self.speed_fluctuation, 0.0, 0.2)
        _check_range('transfer_path_hz', self.transfer_path_hz, 0.0, 1e6)
        _check_range('transfer_path_damping', self.transfer_path_damping, 0.0, 1.0,
                     low_open=True)
        amps = tuple(_check_range(f'te_harmonics_m[{i}]', v, 0.0, 1e-3)
                     for i, v in enumerate(self.te_harmonics_m))
        object.__setattr__(self, 'te_harmonics_m', amps)
        _check_range('runout_modulation', self.runout_modulation, 0.0, 1.0)


def parse_teeth(value: object, *, teeth: int | None = None) -> tuple[int, ...]:
    """Parse spalled-tooth indices from ``"0,2"``, ``[0, 2]`` or ``()`` into a sorted tuple.

    Raises
    ------
    ModelConfigError
        If an entry is not an integer, is negative or (with ``teeth``) not below ``teeth``,
        or is repeated.
    """
    if value is None:
        return ()
    if isinstance(value, str):
        text = value.strip()
        items: list[object] = [t for t in text.replace(' ', ',').split(',') if t] if text else []
    else:
        items = list(value)  # type: ignore[call-overload]
    out: list[int] = []
    for item in items:
        try:
            index = operator.index(item) if not isinstance(item, str) else int(item)
        except (TypeError, ValueError) as exc:
            msg = f'spalled_teeth entry {item!r} is not an integer tooth index'
            raise ModelConfigError(msg) from exc
        upper = (teeth - 1) if teeth is not None else 10_000
        if not 0 <= index <= upper:
            msg = f'spalled_teeth entry {index} is outside the expected range [0, {upper}]'
            raise ModelConfigError(msg)
        out.append(index)
    if len(set(out)) != len(out):
        msg = f'spalled_teeth={tuple(out)!r} names a tooth twice'
        raise ModelConfigError(msg)
    return tuple(sorted(out))


@dataclass(frozen=True)
class SimConfig:
    """Everything one simulation needs.

    Parameters
    ----------
    rpm : float
        Pinion speed in rev/min (steady operation).
    spalled_teeth : tuple of int
        Indices of spalled pinion teeth (0 .. z_p - 1). Tooth 0 enters contact at pinion angle
        ``initial_angle_rad``; tooth j enters ``j * 2 pi / z_p`` later.
    duration_s : float
        Length of the output of :func:`~gear_sim_node.model.simulate` in s.
    fs_hz : float
        Output sample rate in Hz (65,536 Hz as the paper's B&K 3560C).
    noise_std_ms2 : float
        Standard deviation of white sensor noise added to a_py, in m/s^2.
    seed : int or None
        Seed of the noise generator.
    input_torque_nm, load_torque_nm : float
        T_M on the pinion and T_L on the gear in N m (23.5 and 35.3).
    spall : SpallGeometry
        Geometry of the pits on every spalled tooth.
    pair : GearPairParams
        Gear pair, supports, mesh damping and transmission error.
    extensions : ExtensionParams
        Effects beyond the paper, off by default.
    substeps : int
        Integration steps per output sample (1 is converged, see docs/model.md).
    settle_s : float
        Simulated time discarded before the output starts, so the start transient from the
        static equilibrium has decayed, in s.
    initial_angle_rad : float
        Pinion angle at the first output sample.
    anti_alias : bool
        Band-limit the output before sampling, as the acquisition's anti-alias filter does
        (on by default; part of the measurement chain, see docs/model.md and
        :mod:`.antialias`). Off gives the bare samples a(nT) of the model.
    anti_alias_hz : float or None
        Cutoff (-6 dB) of that filter in Hz; ``None``: fs_hz / 2.56 (25.6 kHz at 65,536 Hz,
        the usual DAQ span). Must lie in (0.1 fs, 0.5 fs - transition/2).
    """

    rpm: float = 1500.0
    spalled_teeth: tuple[int, ...] = ()
    duration_s: float = 1.0
    fs_hz: float = 65536.0
    noise_std_ms2: float = 0.0
    seed: int | None = None
    input_torque_nm: float = 23.5
    load_torque_nm: float = 35.3
    spall: SpallGeometry = field(default_factory=SpallGeometry)
    pair: GearPairParams = field(default_factory=GearPairParams)
    extensions: ExtensionParams = field(default_factory=ExtensionParams)
    substeps: int = 1
    settle_s: float = 0.02
    initial_angle_rad: float = 0.0
    anti_alias: bool = True
    anti_alias_hz: float | None = None

    def __post_init__(self) -> None:
        _check_range('rpm', self.rpm, 1.0, 20000.0)
        object.__setattr__(self, 'spalled_teeth',
                           parse_teeth(self.spalled_teeth, teeth=self.pair.pinion.teeth))
        _check_range('duration_s', self.duration_s, 0.0, 3600.0)
        _check_range('fs_hz', self.fs_hz, 1000.0, 1e7)
        _check_range('noise_std_ms2', self.noise_std_ms2, 0.0, 1e6)
        if self.seed is not None:
            _check_int('seed', self.seed, 0, 2**63 - 1)
        _check_range('input_torque_nm', self.input_torque_nm, 0.0, 1e5)
        _check_range('load_torque_nm', self.load_torque_nm, 0.0, 1e5)
        _check_int('substeps', self.substeps, 1, 64)
        _check_range('settle_s', self.settle_s, 0.0, 10.0)
        _check_range('initial_angle_rad', self.initial_angle_rad, -1e3, 1e3)
        if not isinstance(self.anti_alias, bool):
            msg = f'anti_alias={self.anti_alias!r} must be true or false'
            raise ModelConfigError(msg)
        if self.anti_alias_hz is not None:
            # Stop band (cutoff + 2.9 kHz at 65,536 Hz) must end below fs/2.
            _check_range('anti_alias_hz', self.anti_alias_hz, 0.1 * self.fs_hz,
                         0.455 * self.fs_hz)

    @property
    def anti_alias_cutoff_hz(self) -> float:
        """Cutoff of the anti-alias filter in Hz (fs_hz / 2.56 unless set), 0 when off."""
        if not self.anti_alias:
            return 0.0
        return self.anti_alias_hz if self.anti_alias_hz is not None else self.fs_hz / 2.56

    @property
    def shaft_hz(self) -> float:
        """Pinion rotation frequency in Hz."""
        return self.rpm / 60.0

    @property
    def mesh_hz(self) -> float:
        """Mesh frequency f_m = z_p * f_shaft in Hz."""
        return self.shaft_hz * self.pair.pinion.teeth

    @property
    def h_healthy_between(self) -> int | None:
        """H, healthy teeth between two spalled teeth (shorter way round), or None."""
        teeth = self.spalled_teeth
        if len(teeth) != 2:
            return None
        gap = teeth[1] - teeth[0]
        z = self.pair.pinion.teeth
        return min(gap, z - gap) - 1

    def replace(self, **changes: Any) -> SimConfig:
        """A copy with ``changes`` applied (validated again)."""
        return dataclasses.replace(self, **changes)

    def to_dict(self) -> dict[str, Any]:
        """Nested plain-dictionary form (YAML-ready)."""
        out = dataclasses.asdict(self)
        out['spalled_teeth'] = list(self.spalled_teeth)
        return out

    @classmethod
    def from_dict(cls, data: Mapping[str, Any]) -> SimConfig:
        """Build from a nested mapping; unknown keys raise :class:`ModelConfigError`."""
        return _build(cls, data, 'config')


def _build(kind: type[_T], data: Mapping[str, Any], where: str) -> _T:
    if not isinstance(data, Mapping):
        msg = f'{where}={data!r} must be a mapping'
        raise ModelConfigError(msg)
    fields = {f.name: f for f in dataclasses.fields(kind)}  # type: ignore[arg-type]
    unknown = sorted(set(data) - set(fields))
    if unknown:
        msg = f'{where} has unknown keys {unknown} (expected some of {sorted(fields)})'
        raise ModelConfigError(msg)
    nested = {'bearing': BearingParams, 'pinion': GearParams, 'gear': GearParams,
              'spall': SpallGeometry, 'pair': GearPairParams, 'extensions': ExtensionParams}
    kwargs: dict[str, Any] = {}
    for key, value in data.items():
        if key in nested and isinstance(value, Mapping):
            base = None
            if key == 'gear':
                base = _default_gear()
            sub = _build(nested[key], value, f'{where}.{key}')
            if base is not None:
                given = {k: getattr(sub, k) for k in value}
                sub = dataclasses.replace(base, **given)
            kwargs[key] = sub
        elif key == 'spalled_teeth':
            kwargs[key] = parse_teeth(value)
        else:
            kwargs[key] = value
    try:
        return kind(**kwargs)
    except TypeError as exc:
        msg = f'{where}: {exc}'
        raise ModelConfigError(msg) from exc


def load_config(path: str | Path, **overrides: Any) -> SimConfig:
    """Read a :class:`SimConfig` from a YAML file (nested keys as in :meth:`SimConfig.to_dict`).

    Parameters
    ----------
    path : str or Path
        YAML file whose top level is a mapping of :class:`SimConfig` fields.
    **overrides
        Top-level fields replacing those of the file.
    """
    from gear_msgs_py.yaml_io import safe_load

    try:
        text = Path(path).read_text(encoding='utf-8')
    except OSError as exc:
        msg = f'model config {str(path)!r} cannot be read: {exc}'
        raise ModelConfigError(msg) from exc
    data = safe_load(text) or {}
    if not isinstance(data, Mapping):
        msg = f'model config {str(path)!r} must hold a mapping at the top level'
        raise ModelConfigError(msg)
    merged = {**data, **overrides}
    return SimConfig.from_dict(merged)
