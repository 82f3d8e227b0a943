"""The 6-DOF gear-pair model of Eq. 11 as a linear time-varying system.

Also its exact step-by-step discretisation.

Coordinates
-----------
Eq. 11 has x_p, y_p, theta_p, x_g, y_g, theta_g. The two rotations enter the mesh only through
the dynamic transmission error along the line of action, q = r_bp theta_p - r_bg theta_g (the
nominal rotation cancels: r_bp omega_p = r_bg omega_g). Subtracting r_bg/I_g times the gear's
rotation equation from r_bp/I_p times the pinion's gives

    m_e q'' + F_pg = F_0,   m_e = 1 / (r_bp^2/I_p + r_bg^2/I_g),
    F_0 = m_e (r_bp T_M / I_p + r_bg T_L / I_g),

exactly, while the remaining rigid-body rotation (no restoring force) is the imposed steady
speed and is not integrated.

The bearings of Eq. 11 are isotropic (one k_b and one c_b per shaft, in x and in y, Table 1),
and the mesh force acts along the line of action, the direction (cos phi, sin phi). Written in
that direction, u = x cos phi + y sin phi, and across it, w = -x sin phi + y cos phi, the
translations of each shaft separate exactly:

    m_p u_p'' + c_bp u_p' + k_bp u_p = -F_pg,   m_p w_p'' + c_bp w_p' + k_bp w_p = 0,

and the same for the gear with +F_pg. No force drives w: from the static equilibrium (on the
line of action) it stays zero, whatever k_m(t) and e(t) do. So the integrated state is
z = [u_p, u_g, q] and its velocities: 6 states instead of 10, the same solution. (With the
default phi = 90 degrees, u is y and w is -x.)

Mesh deflection (Eq. 12, derived)
---------------------------------
With the mesh force acting on the pinion as -F_pg (cos phi, sin phi) and resisting its
rotation, as Eq. 11 states, potential-energy consistency requires the compression along the
line of action

    delta = (x_p - x_g) cos phi + (y_p - y_g) sin phi + q - e(t) = u_p - u_g + q - e(t),
    F_pg = k_m(t) delta + c_m(t) delta',

i.e. delta = g . z - e with g = [1, -1, 1]. (The printed Eq. 12 mixes x and y terms and
carries a stray minus sign.)

Mesh damping: c_m = 2 zeta sqrt(k_m m_e) with zeta = 0.07 by default (the paper defers to
[48]); it follows k_m in time.

Discretisation
--------------
Given k_m the system is linear: s' = A(k) s + b_F F_0 + b_e(k) e + b_de(k) e'. Over one
step with k frozen at the step's midpoint value and e linear in time (first-order hold) the
solution is exact: s_{n+1} = Phi(k) s_n + G0(k) e_n + G1(k) e_{n+1} + g_F(k) F_0, with Phi, G0, G1
and g_F from one matrix exponential of an augmented matrix. They are tabulated on a grid of
k and interpolated linearly; the tables for steps h / 2^j (j = 0..J) let the integrator split a
step exactly where a tooth pair enters or leaves contact (the jumps of k_m).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import lru_cache

import numpy as np

from gear_sim_node.model.geometry import PairGeometry
from gear_sim_node.model.matrix_exponential import expm
from gear_sim_node.model.params import GearPairParams

__all__ = ['N_PACKED', 'N_STATES', 'DiscreteTables', 'LinearGearModel', 'build_tables']

#: Degrees of freedom integrated: u_p, u_g (along the line of action) and q.
N_DOF = 3
#: Number of states: the 3 displacements and their velocities.
N_STATES = 2 * N_DOF
#: Split resolution of an event step: 2^-SPLIT_LEVELS of a step.
SPLIT_LEVELS = 16
_N_K = 512


@dataclass(frozen=True, eq=False)
class LinearGearModel:
    """Mass, support and coupling data of Eq. 11 along the line of action (SI units).

    Each array has one entry per degree of freedom [u_p, u_g, q] (module docstring).
    """

    masses: np.ndarray
    k_support: np.ndarray
    c_support: np.ndarray
    coupling: np.ndarray
    m_e: float
    zeta: float
    r_bp: float
    r_bg: float
    inertia_p: float
    inertia_g: float

    @classmethod
    def from_params(cls, pair: GearPairParams) -> LinearGearModel:
        """Build from the pair parameters."""
        geo = PairGeometry.from_params(pair)
        r_bp = geo.pinion.base_radius_m
        r_bg = geo.gear.base_radius_m
        ip, ig = pair.pinion.inertia_kgm2, pair.gear.inertia_kgm2
        m_e = 1.0 / (r_bp**2 / ip + r_bg**2 / ig)
        mp, mg = pair.pinion.mass_kg, pair.gear.mass_kg
        kb_p, kb_g = pair.pinion.bearing.stiffness_n_per_m, pair.gear.bearing.stiffness_n_per_m
        cb_p, cb_g = pair.pinion.bearing.damping_ns_per_m, pair.gear.bearing.damping_ns_per_m
        return cls(
            masses=np.array([mp, mg, m_e]),
            k_support=np.array([kb_p, kb_g, 0.0]),
            c_support=np.array([cb_p, cb_g, 0.0]),
            coupling=np.array([1.0, -1.0, 1.0]),
            m_e=m_e, zeta=pair.mesh_damping_ratio, r_bp=r_bp, r_bg=r_bg,
            inertia_p=ip, inertia_g=ig)

    def static_force(self, input_torque_nm: float, load_torque_nm: float) -> float:
        """F_0 = m_e (r_bp T_M / I_p + r_bg T_L / I_g), the mean mesh force in N."""
        return self.m_e * (self.r_bp * input_torque_nm / self.inertia_p
                           + self.r_bg * load_torque_nm / self.inertia_g)

    def mesh_damping(self, k: np.ndarray | float) -> np.ndarray:
        """c_m = 2 zeta sqrt(k_m m_e) in N s/m."""
        c = np.asarray(k) * self.m_e
        if isinstance(c, np.ndarray):  # an array: one temporary, updated in place
            np.sqrt(c, out=c)
            c *= 2.0 * self.zeta
            return c
        return 2.0 * self.zeta * np.sqrt(c)

    def system_matrix(self, k: float) -> np.ndarray:
        """A(k) of s' = A s + ... for s = [z, z']."""
        return self.system_matrices(np.array([float(k)]))[0]

    def system_matrices(self, ks: np.ndarray) -> np.ndarray:
        """A(k) for each k of ``ks`` (N/m): shape (len(ks), 6, 6)."""
        n = N_DOF
        ks = np.asarray(ks, dtype=float)
        c = self.mesh_damping(ks)
        gg = np.outer(self.coupling, self.coupling)
        minv = 1.0 / self.masses
        a = np.zeros((ks.shape[0], 2 * n, 2 * n))
        a[:, :n, n:] = np.eye(n)
        a[:, n:, :n] = -minv[None, :, None] * (np.diag(self.k_support)[None]
                                               + ks[:, None, None] * gg[None])
        a[:, n:, n:] = -minv[None, :, None] * (np.diag(self.c_support)[None]
                                               + c[:, None, None] * gg[None])
        return a

    def input_vectors(self) -> tuple[np.ndarray, np.ndarray]:
        """(b_g, b_F): state derivative per unit mesh force along g and per unit F_0."""
        n = N_DOF
        b_g = np.zeros(2 * n)
        b_g[n:] = self.coupling / self.masses
        b_f = np.zeros(2 * n)
        b_f[2 * n - 1] = 1.0 / self.m_e
        return b_g, b_f

    def augmented(self, k: float) -> tuple[np.ndarray, np.ndarray]:
        """Frozen-k system with its inputs as states, and the output row of a_LOA.

        x = [s (6), e, e', F_0] with x' = A_x x (e, e' and F_0 held constant) and
        a_LOA = c_x . x, the pinion acceleration along the line of action
        u_p'' = (-k_b u_p - c_b u_p' - F_pg)/m_p (Eqs. 11-12). Used for the anti-alias
        treatment of the stiffness jumps (:mod:`.antialias`).
        """
        n = N_STATES
        c = float(self.mesh_damping(k))
        b_g, b_f = self.input_vectors()
        a_x = np.zeros((n + 3, n + 3))
        a_x[:n, :n] = self.system_matrix(k)
        a_x[:n, n] = k * b_g
        a_x[:n, n + 1] = c * b_g
        a_x[:n, n + 2] = b_f
        g = self.coupling
        mp, kb, cb = self.masses[0], self.k_support[0], self.c_support[0]
        c_x = np.zeros(n + 3)
        c_x[0] = -kb / mp
        c_x[N_DOF] = -cb / mp
        c_x[:N_DOF] -= k * g / mp
        c_x[N_DOF:n] -= c * g / mp
        c_x[n] = k / mp
        c_x[n + 1] = c / mp
        return a_x, c_x

    def natural_frequencies_hz(self, k: float) -> np.ndarray:
        """Undamped natural frequencies along the line of action at mesh stiffness k, in Hz.

        Sorted; these are the modes the mesh drives. The modes across it,
        sqrt(k_b / m) / (2 pi) per shaft, are not driven (module docstring) and not listed.
        """
        kk = np.diag(self.k_support) + k * np.outer(self.coupling, self.coupling)
        # K z = w^2 M z with M diagonal: the symmetric M^-1/2 K M^-1/2 has the same w^2.
        m_half = 1.0 / np.sqrt(np.asarray(self.masses, dtype=float))
        w2 = np.linalg.eigvalsh(kk * np.outer(m_half, m_half))
        return np.sqrt(np.clip(w2, 0.0, None)) / (2 * math.pi)

    def static_state(self, k: float, force_n: float, e_m: float = 0.0) -> np.ndarray:
        """Equilibrium state for constant k, F_0 and e."""
        kk = np.diag(self.k_support) + k * np.outer(self.coupling, self.coupling)
        rhs = np.zeros(N_DOF)
        rhs[N_DOF - 1] = force_n
        rhs += k * e_m * self.coupling
        z = np.linalg.solve(kk, rhs)
        return np.concatenate([z, np.zeros(N_DOF)])


#: Rows of one packed table entry: the 6 columns of Phi, then G0, G1, g_F.
N_PACKED = N_STATES + 3


@dataclass(frozen=True, eq=False)
class DiscreteTables:
    """Tabulated one-step maps on a uniform k grid, for steps h / 2^j, j = 0..SPLIT_LEVELS.

    ``packed`` holds them as the integrator reads them, shape (J+1, N_k, 2 * 9, 6): for grid
    point i, rows 0-5 are the columns of Phi(k_i), rows 6-8 are G0, G1 and g_F (so each row
    is contiguous over the state index and the matrix-vector product vectorises), and rows
    9-17 the same for the difference to the next grid point, M(k_{i+1}) - M(k_i), so that the
    linear interpolation M(k_i) + w (M(k_{i+1}) - M(k_i)) costs one multiply-add per entry.
    ``phi`` (J+1, N_k, 6, 6), ``g0``, ``g1``, ``gf`` (J+1, N_k, 6) are views of it.
    """

    k0: float
    dk: float
    step_s: float
    packed: np.ndarray

    @property
    def phi(self) -> np.ndarray:
        """Phi(k_i) per level and grid point, (J+1, N_k, 6, 6)."""
        return np.swapaxes(self.packed[:, :, :N_STATES, :], 2, 3)

    @property
    def g0(self) -> np.ndarray:
        """G0(k_i): response at the step end to the excitation force at its start."""
        return self.packed[:, :, N_STATES, :]

    @property
    def g1(self) -> np.ndarray:
        """G1(k_i): response at the step end to the excitation force at its end."""
        return self.packed[:, :, N_STATES + 1, :]

    @property
    def gf(self) -> np.ndarray:
        """g_F(k_i): response at the step end to a unit F_0 over the step."""
        return self.packed[:, :, N_STATES + 2, :]

    @property
    def k_max(self) -> float:
        """Upper end of the table."""
        return self.k0 + self.dk * (self.packed.shape[1] - 1)


def _augmented_matrices(model: LinearGearModel, ks: np.ndarray) -> np.ndarray:
    """M(k) (n_k, 10, 10) whose exponential e^{M h} holds Phi and the input integrals."""
    n = N_STATES
    b_g, b_f = model.input_vectors()
    aug = np.zeros((len(ks), n + 4, n + 4))
    aug[:, :n, :n] = model.system_matrices(ks)
    aug[:, :n, n] = b_g
    aug[:, :n, n + 1] = b_f
    aug[:, n, n + 2] = 1.0
    aug[:, n + 1, n + 3] = 1.0
    return aug


def _step_maps(model: LinearGearModel, ks: np.ndarray, h: float, ex: np.ndarray
               ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Phi, G0, G1, g_F for step ``h`` from ex = e^{M h} (:func:`_augmented_matrices`)."""
    n = N_STATES
    phi = ex[:, :n, :n]
    p_g = ex[:, :n, n]            # int_0^h e^{A(h-s)} ds b_g
    q_g = ex[:, :n, n + 2] / h    # int_0^h e^{A(h-s)} s/h ds b_g
    p_f = ex[:, :n, n + 1]
    c = model.mesh_damping(ks)[:, None]
    kk = ks[:, None]
    # -g F_pg contains +g (k e + c e'): the excitation force u(t) = k e(t) + c e' along g,
    # with e linear over the step (first-order hold, e' the secant slope).
    g0 = kk * p_g - kk * q_g - c * p_g / h
    g1 = kk * q_g + c * p_g / h
    return phi, g0, g1, p_f


@lru_cache(maxsize=8)
def _tables_cached(pair: GearPairParams, step_s: float, k_lo: float, k_hi: float
                   ) -> DiscreteTables:
    model = LinearGearModel.from_params(pair)
    ks = np.linspace(k_lo, k_hi, _N_K)
    levels = SPLIT_LEVELS + 1
    phi = np.empty((levels, _N_K, N_STATES, N_STATES))
    g0 = np.empty((levels, _N_K, N_STATES))
    g1 = np.empty_like(g0)
    gf = np.empty_like(g0)
    # One matrix exponential for the shortest step h / 2^J, then e^{M 2t} = (e^{M t})^2 up to
    # the full step: the squarings expm itself would do, and 11x fewer exponentials.
    aug = _augmented_matrices(model, ks)
    ex = expm(aug * (step_s / 2**SPLIT_LEVELS))
    for j in range(SPLIT_LEVELS, -1, -1):
        phi[j], g0[j], g1[j], gf[j] = _step_maps(model, ks, step_s / 2**j, ex)
        if j:
            ex = ex @ ex
    value = np.concatenate([np.swapaxes(phi, 2, 3), g0[:, :, None, :], g1[:, :, None, :],
                            gf[:, :, None, :]], axis=2)
    diff = np.zeros_like(value)
    diff[:, :-1] = value[:, 1:] - value[:, :-1]
    packed = np.ascontiguousarray(np.concatenate([value, diff], axis=2))
    packed.setflags(write=False)
    return DiscreteTables(k0=float(ks[0]), dk=float(ks[1] - ks[0]), step_s=step_s,
                          packed=packed)


def build_tables(pair: GearPairParams, step_s: float, k_min: float, k_max: float
                 ) -> DiscreteTables:
    """Tables covering [k_min, k_max] (widened and rounded so that small changes reuse them)."""
    lo = 10 ** (math.floor(math.log10(0.5 * k_min) * 8) / 8)
    hi = 10 ** (math.ceil(math.log10(1.5 * k_max) * 8) / 8)
    return _tables_cached(pair, float(step_s), lo, hi)
