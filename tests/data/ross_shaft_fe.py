"""Reference natural frequencies from ROSS for tests/test_shaft_fe.py.

With ROSS installed (make setup-ross, requirements-ross.txt: ross-rotordynamics 2.3.0 with
plotly < 6), tests/test_ross_live.py imports the rotors below and checks them against the
recorded figures.  Run as a script, in a venv with ROSS:

    PYTHONPATH=src/amb_plant .venv/bin/python tests/data/ross_shaft_fe.py

It writes tests/data/ross_stepped_rotor.yaml (the stepped rotor through
amb_plant.ross_import as a model: matrices config) and prints the figures pasted into
tests/test_shaft_fe.py: the lateral natural frequencies
[rad/s] of one plane at rest from ROSS's assembled rotor.M(0) and rotor.K(0), restricted to
the lateral coordinates (x, y, alpha, beta; axial and torsional ones are uncoupled at rest).
ROSS's own rotor.run_modal(speed=0).wn gives the same frequencies (to 1e-9).
"""

import math

import numpy as np
import ross as rs
import scipy.linalg

STEEL = rs.Material(name="steel_test", rho=7810.0, E=211e9, G_s=81.2e9)
SECTIONS = [(0.20, 0.05, 0.0), (0.30, 0.08, 0.04), (0.25, 0.06, 0.0)]  # (L, od, id) [m]
ELEMENT = 0.05  # [m]
DISKS = [(0.30, 5.0, 0.01, 0.02), (0.60, 3.0, 0.006, 0.012)]  # (z, m, I_t, I_p)
BEARINGS = (0.05, 0.70)  # [m]
STIFFNESS = 1.0e5  # k_i k_p - k_s [N/m]


def node(z: float) -> int:
    return round(z / ELEMENT)


def lateral_frequencies(rotor, count: int) -> list[float]:
    mass, stiffness = rotor.M(0), rotor.K(0)
    dof = rotor.number_dof
    lateral = [k for k in range(mass.shape[0]) if k % dof in (0, 1, 3, 4)]
    values = scipy.linalg.eigh(stiffness[np.ix_(lateral, lateral)],
                               mass[np.ix_(lateral, lateral)], eigvals_only=True)
    w = np.sqrt(np.abs(values)) * np.sign(values)
    return [float(v) for v in w[::2][:count]]  # x and y planes alike: every other one


def whirl_frequencies(rotor, speed: float, count: int) -> list[float]:
    """Positive imaginary parts of the lateral roots of M q'' + speed G q' + K q = 0."""
    dof = rotor.number_dof
    mass = rotor.M(speed)
    lateral = [k for k in range(mass.shape[0]) if k % dof in (0, 1, 3, 4)]
    pick = np.ix_(lateral, lateral)
    m, k, g = mass[pick], rotor.K(speed)[pick], rotor.G()[pick]
    n = m.shape[0]
    a = np.block([[np.zeros((n, n)), np.eye(n)],
                  [-np.linalg.solve(m, k), -np.linalg.solve(m, speed * g)]])
    values = np.linalg.eigvals(a)
    return sorted(float(v) for v in values.imag if v > 1e-3)[:count]


def anisotropic():
    """The stepped rotor on unequal, anisotropic springs: (kxx, kyy) per bearing [N/m]."""
    rotor = stepped(None)
    bearings = [rs.BearingElement(n=node(BEARINGS[0]), kxx=1.0e5, kyy=2.0e5, cxx=0.0),
                rs.BearingElement(n=node(BEARINGS[1]), kxx=1.5e5, kyy=0.8e5, cxx=0.0)]
    return rs.Rotor(rotor.shaft_elements, rotor.disk_elements, bearings)


def stepped(bearing_stiffness: float | None):
    shaft = []
    for length, od, id_ in SECTIONS:
        n = round(length / ELEMENT)
        shaft += [rs.ShaftElement(L=length / n, idl=id_, odl=od, material=STEEL,
                                  shear_effects=True, rotary_inertia=True, gyroscopic=True)
                  for _ in range(n)]
    disks = [rs.DiskElement(n=node(z), m=m, Id=it, Ip=ip) for z, m, it, ip in DISKS]
    k = bearing_stiffness or 0.0
    bearings = [rs.BearingElement(n=node(z), kxx=k, kyy=k, cxx=0.0) for z in BEARINGS]
    return rs.Rotor(shaft, disks, bearings)


def uniform_timoshenko(elements: int = 40):
    length, od = 0.3, 0.1  # L / D = 3
    shaft = [rs.ShaftElement(L=length / elements, idl=0.0, odl=od, material=STEEL,
                             shear_effects=True, rotary_inertia=True, gyroscopic=True)
             for _ in range(elements)]
    return rs.Rotor(shaft, [], [rs.BearingElement(n=0, kxx=0.0, kyy=0.0, cxx=0.0),
                                rs.BearingElement(n=elements, kxx=0.0, kyy=0.0, cxx=0.0)])


def seed002_shaft(per_span: int = 12):
    """Seed 002's shaft (m' = 0.558 kg/m, EI = 83.64 N m^2 as a solid steel-like circle) and
    disks as Euler-Bernoulli elements (no shear, rotary inertia or shaft gyroscopics), free."""
    length, mass_per_length, ei, rho = 0.4572, 0.558, 83.64, 7810.0
    diameter = math.sqrt(4 * mass_per_length / rho / math.pi)
    e = ei / (math.pi * diameter ** 4 / 64)
    material = rs.Material(name="seed002_shaft", rho=rho, E=e, G_s=e / 2.6)
    cuts = [0.0, 0.104, 0.2286, 0.3532, length]  # disks at the nodes
    shaft = [rs.ShaftElement(L=(b - a) / per_span, idl=0.0, odl=diameter, material=material,
                             shear_effects=False, rotary_inertia=False, gyroscopic=False)
             for a, b in zip(cuts[:-1], cuts[1:], strict=True) for _ in range(per_span)]
    disks = [rs.DiskElement(n=2 * per_span, m=0.618, Id=2.2059e-4, Ip=4.4117e-4),
             rs.DiskElement(n=per_span, m=0.1984412, Id=4.2836e-5, Ip=8.5671e-5),
             rs.DiskElement(n=3 * per_span, m=0.1984412, Id=4.2836e-5, Ip=8.5671e-5)]
    free = [rs.BearingElement(n=0, kxx=0.0, kyy=0.0, cxx=0.0),
            rs.BearingElement(n=4 * per_span, kxx=0.0, kyy=0.0, cxx=0.0)]
    return rs.Rotor(shaft, disks, free)


def main() -> None:
    print("ross", rs.__version__)
    print("stepped free-free", lateral_frequencies(stepped(None), 8))
    print("stepped pd", lateral_frequencies(stepped(STIFFNESS), 8))
    print("timoshenko L/D=3 free-free", lateral_frequencies(uniform_timoshenko(), 6))
    print("seed 002 shaft free-free", lateral_frequencies(seed002_shaft(), 6))
    print("run_modal(0).wn of stepped pd", sorted(stepped(STIFFNESS).run_modal(speed=0.0).wn)[:6])
    for speed in (0.0, 2000.0):
        print(f"anisotropic at {speed} rad/s", whirl_frequencies(anisotropic(), speed, 8))


def export_stepped(path: str) -> None:
    """The stepped rotor (ROSS bearings of zero stiffness) as a model: matrices config."""
    from amb_plant.ross_import import matrices_section, write_config

    section = matrices_section(stepped(None), bearing_nodes=[node(z) for z in BEARINGS],
                               sensor_nodes=[node(z) for z in BEARINGS],
                               unbalance_node=node(DISKS[0][0]))
    bench = {"rotor": {"speed": 0.0},
             "bearings": {"k_s": 2.0e5, "k_i": 100.0, "current_limit": 5.0},
             "controller": {"input": "raw"}, "sample_time": 1.0e-4}
    write_config(path, section, bench)


if __name__ == "__main__":
    main()
    export_stepped("tests/data/ross_stepped_rotor.yaml")
