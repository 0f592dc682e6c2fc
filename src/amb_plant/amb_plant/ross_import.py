"""A ROSS rotor as a bench model through the matrix path (``model: matrices``; no rclpy).

ROSS (ross-rotordynamics, an optional extra in a venv of its own: ``pip install
ross-rotordynamics==2.3.0 'plotly<6'``) assembles a ``ross.Rotor`` from its element library
(shaft elements, disks, seals, bearings) with six coordinates per node
[x, y, z, alpha, beta, theta].  ``matrices_section`` keeps the lateral ones and orders them
by bending plane, q = [x plane (x_i, beta_i), y plane (y_i, -alpha_i)] (beta = dx/dz,
alpha = -dy/dz, so both planes have the same blocks, as ``shaft_fe``), and returns the
``matrices.*`` keys: M, C, G (per unit speed) and K of the rotor at rest, B for forces at
the bearing nodes a, b (axes x_a, x_b, y_a, y_b), C_sensor at the sensor nodes c, d and
B_unbalance at a disk node.  ROSS's own bearing and seal elements stay in K and C; the
magnetic bearings act at the bearing nodes.  Only numpy is needed here, so the function
runs in ROSS's environment; ``write_config`` stores a config as JSON (which YAML reads) for
the bench's; ``python -m amb_plant.ross_import`` does both for a rotor file saved by
``ross.Rotor.save``.
"""

from __future__ import annotations

import json
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

LATERAL = {"x": 0, "y": 1, "alpha": 3, "beta": 4}  # of ROSS's six coordinates per node


def plane_transformation(nodes: int, dof: int = 6) -> np.ndarray:
    """T with q_ross = T q: q = [x_i, beta_i per node, then y_i, -alpha_i per node]."""
    t = np.zeros((nodes * dof, 4 * nodes))
    for i in range(nodes):
        t[i * dof + LATERAL["x"], 2 * i] = 1.0
        t[i * dof + LATERAL["beta"], 2 * i + 1] = 1.0
        t[i * dof + LATERAL["y"], 2 * nodes + 2 * i] = 1.0
        t[i * dof + LATERAL["alpha"], 2 * nodes + 2 * i + 1] = -1.0
    return t


def _forces(nodes: int, at: Sequence[int]) -> np.ndarray:
    """(4 n x 2k) unit forces in x at each node of ``at``, then in y, in the plane order."""
    plane = np.zeros((2 * nodes, len(at)))
    for column, node in enumerate(at):
        plane[2 * node, column] = 1.0
    return np.kron(np.eye(2), plane)


def matrices_section(rotor: Any, bearing_nodes: Sequence[int], sensor_nodes: Sequence[int],
                     unbalance_node: int | None = None) -> dict[str, list]:
    """The ``matrices.*`` values of a ross.Rotor (module docstring); lists of rows."""
    dof = rotor.number_dof
    nodes = rotor.M(0).shape[0] // dof
    t = plane_transformation(nodes, dof)
    mass, stiffness, damping = (t.T @ m @ t for m in (rotor.M(0), rotor.K(0), rotor.C(0)))
    # ROSS: M q'' + (C + Omega G) q' + K q = F; in the plane order G has the sign of seed 000
    # eq. 9 (the test compares the whirl of the same rotor as shaft_elements)
    gyroscopic = t.T @ rotor.G() @ t
    section = {"M": 0.5 * (mass + mass.T), "C": 0.5 * (damping + damping.T),
               "G": 0.5 * (gyroscopic - gyroscopic.T), "K": 0.5 * (stiffness + stiffness.T),
               "B": _forces(nodes, bearing_nodes), "C_sensor": _forces(nodes, sensor_nodes).T}
    if unbalance_node is not None:
        section["B_unbalance"] = _forces(nodes, [unbalance_node])
    return {key: value.tolist() for key, value in section.items()}


def write_config(path: str | Path, section: Mapping[str, list], bench: Mapping[str, Any]) -> None:
    """A ``model: matrices`` config of a matrices section and the bench keys (JSON is YAML)."""
    tree = {"model": "matrices", "matrices": dict(section), **bench}
    Path(path).write_text(json.dumps(tree) + "\n", encoding="utf-8")


def main(argv: Sequence[str] | None = None) -> int:
    """``python -m amb_plant.ross_import ROTOR.toml -o CONFIG.yaml --bearing-nodes A B ...``
    in ROSS's environment: a rotor saved by ``ross.Rotor.save`` as a bench config."""
    import argparse

    import ross  # the optional extra: only this command needs it

    parser = argparse.ArgumentParser(prog="python -m amb_plant.ross_import",
                                     description=main.__doc__)
    parser.add_argument("rotor", help="file written by ross.Rotor.save")
    parser.add_argument("-o", "--output", required=True, metavar="CONFIG.yaml")
    parser.add_argument("--bearing-nodes", type=int, nargs=2, required=True, metavar="N")
    parser.add_argument("--sensor-nodes", type=int, nargs=2, required=True, metavar="N")
    parser.add_argument("--unbalance-node", type=int, default=None, metavar="N")
    parser.add_argument("--k-s", type=float, required=True, help="bearings.k_s [N/m]")
    parser.add_argument("--k-i", type=float, required=True, help="bearings.k_i [N/A]")
    parser.add_argument("--current-limit", type=float, required=True, help="[A]")
    parser.add_argument("--sample-time", type=float, required=True, help="[s]")
    args = parser.parse_args(argv)
    rotor = ross.Rotor.load(args.rotor)
    section = matrices_section(rotor, args.bearing_nodes, args.sensor_nodes,
                               args.unbalance_node)
    bench = {"bearings": {"k_s": args.k_s, "k_i": args.k_i,
                          "current_limit": args.current_limit},
             "controller": {"input": "raw"}, "sample_time": args.sample_time}
    write_config(args.output, section, bench)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
