"""Contact law of the grains: size classes, atom types, per-type-pair tables, time step.

LIGGGHTS `pair_style gran model hooke/stiffness tangential history` takes the
linear spring-dashpot law through `fix property/global NAME peratomtypepair N
<N*N values, row-major>` tables: kn, kt [N/m], gamman, gammat [1/s] (damping
per unit effective mass; the force is kn delta - gamman m_eff v_n) and
coefficientFriction [-]. It takes no restitution, so gamman comes from e:

    zeta = -ln e / sqrt(pi^2 + ln^2 e),   gamman = 2 zeta sqrt(kn / m_eff),

which gives e = exp(-pi zeta / sqrt(1 - zeta^2)) for a linear damped contact
(physics.md section 2, with nu = gamman m_eff). m_eff is m_i m_j / (m_i + m_j)
between two moving grains and the moving grain's mass against a wall or a
frozen bed grain (LIGGGHTS treats a frozen grain as infinitely heavy). A
single damping for every pair would let e drift between about 0.45 and 0.56
over a 10 % polydispersity, so each size class gets its own atom type.

Tangential damping: the source gives none; gammat = gamman / 2 is used here
(it worked in the LIGGGHTS probes, see shared/docs/liggghts.md). Friction:
the material's mu for every pair, grain-wall and grain-bed included.

Atom types: 1..K are the K size classes (equal number fractions, diameters at
the centres of K equal bins over d (1 +- polydispersity): the discrete version
of a uniform spread), type K+1 is the frozen bed grains (diameter d) and the
walls (planes and meshes): both see a grain as an infinitely heavy partner, so
they share every table entry.
"""
import math
from dataclasses import dataclass

import numpy as np

GAMMAT_OVER_GAMMAN = 0.5  # tangential damping choice (see module docstring)


@dataclass(frozen=True)
class SizeClass:
    """One grain size class: its LIGGGHTS atom type, diameter [m], number fraction [-]."""

    atom_type: int
    diameter: float
    number_fraction: float

    @property
    def radius(self):
        """Radius [m]."""
        return 0.5 * self.diameter


@dataclass(frozen=True)
class ContactTables:
    """Per-type-pair tables (n_types x n_types, numpy arrays) for fix property/global.

    kn, kt [N/m]; gamman, gammat [1/s] per unit effective mass; friction [-];
    effective_mass [kg] used for each pair's damping.
    """

    n_types: int
    kn: np.ndarray
    kt: np.ndarray
    gamman: np.ndarray
    gammat: np.ndarray
    friction: np.ndarray
    effective_mass: np.ndarray

    def row_major(self, name):
        """The table `name` flattened row-major, as `peratomtypepair N` expects."""
        return [float(v) for v in getattr(self, name).reshape(-1)]


def grain_mass(diameter, particle_density):
    """Mass [kg] of a sphere of diameter [m] and density [kg/m3]."""
    return particle_density * math.pi * diameter ** 3 / 6.0


def grain_volume(diameter):
    """Volume [m3] of a sphere of diameter [m]."""
    return math.pi * diameter ** 3 / 6.0


def size_classes(material):
    """The grain size classes of a GrainMaterial (atom types 1..K), smallest first.

    Diameters [m] at the centres of K equal bins over d (1 - p) .. d (1 + p),
    each with number fraction 1/K (K = material.size_classes, p its polydispersity).
    """
    count = material.size_classes
    d = material.mean_diameter
    p = material.polydispersity
    classes = []
    for k in range(count):
        centre = -1.0 + (2.0 * k + 1.0) / count  # bin centre on [-1, 1]
        classes.append(SizeClass(atom_type=k + 1, diameter=d * (1.0 + p * centre),
                                 number_fraction=1.0 / count))
    return tuple(classes)


def bed_atom_type(material):
    """Atom type of the frozen bed grains and of the walls: size_classes + 1."""
    return material.size_classes + 1


def damping_ratio(restitution):
    """Damping ratio zeta [-] of a linear spring-dashpot contact with restitution e."""
    log_e = math.log(restitution)
    return -log_e / math.sqrt(math.pi ** 2 + log_e ** 2)


def normal_damping(restitution, stiffness, effective_mass):
    """gamman [1/s]: 2 zeta sqrt(kn / m_eff) for restitution e, kn [N/m], m_eff [kg]."""
    return 2.0 * damping_ratio(restitution) * math.sqrt(stiffness / effective_mass)


def restitution_from_damping(gamman, stiffness, effective_mass):
    """Restitution [-] of a linear contact with gamman [1/s], kn [N/m], m_eff [kg].

    The analytic inverse of normal_damping: e = exp(-pi zeta / sqrt(1 - zeta^2)),
    zeta = gamman / (2 sqrt(kn / m_eff)).
    """
    zeta = gamman / (2.0 * math.sqrt(stiffness / effective_mass))
    if zeta >= 1.0:
        return 0.0
    return math.exp(-math.pi * zeta / math.sqrt(1.0 - zeta ** 2))


def contact_duration(stiffness, effective_mass, restitution):
    """Duration [s] of a linear damped contact: pi / (omega0 sqrt(1 - zeta^2))."""
    zeta = damping_ratio(restitution)
    return math.pi * math.sqrt(effective_mass / stiffness) / math.sqrt(1.0 - zeta ** 2)


def time_step(material, numerics):
    """Time step [s]: numerics.time_step if set, else fraction * sqrt(m_min / kn).

    m_min is the mass of the smallest size class. The default fraction 0.088
    puts about 26 steps in the shortest grain-grain contact (restitution within
    0.02 of its target, shared/docs/liggghts.md).
    """
    if numerics.time_step is not None:
        return numerics.time_step
    smallest = min(c.diameter for c in size_classes(material))
    mass = grain_mass(smallest, material.particle_density)
    return numerics.time_step_fraction * math.sqrt(mass / material.normal_stiffness)


def contact_tables(material):
    """The per-type-pair tables (ContactTables) of a GrainMaterial.

    Grain-grain pairs (types 1..K): m_eff = m_i m_j / (m_i + m_j). Pairs with the
    bed/wall type K+1: m_eff = the moving grain's mass. The bed-bed entry (two
    frozen grains never interact) uses m_eff = m_bed / 2, as two free bed grains would.
    """
    classes = size_classes(material)
    n_types = len(classes) + 1
    masses = [grain_mass(c.diameter, material.particle_density) for c in classes]
    bed_mass = grain_mass(material.mean_diameter, material.particle_density)
    effective_mass = np.empty((n_types, n_types))
    for i in range(n_types):
        for j in range(n_types):
            if i < n_types - 1 and j < n_types - 1:
                effective_mass[i, j] = masses[i] * masses[j] / (masses[i] + masses[j])
            elif i < n_types - 1:
                effective_mass[i, j] = masses[i]
            elif j < n_types - 1:
                effective_mass[i, j] = masses[j]
            else:
                effective_mass[i, j] = 0.5 * bed_mass
    kn = np.full((n_types, n_types), material.normal_stiffness)
    kt = np.full((n_types, n_types), material.tangential_stiffness)
    friction = np.full((n_types, n_types), material.friction)
    gamman = np.vectorize(lambda m: normal_damping(material.restitution,
                                                   material.normal_stiffness, m))(effective_mass)
    return ContactTables(n_types=n_types, kn=kn, kt=kt, gamman=gamman,
                         gammat=GAMMAT_OVER_GAMMAN * gamman, friction=friction,
                         effective_mass=effective_mass)
